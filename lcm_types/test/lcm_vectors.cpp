// lcm_vectors: the C++ side of the cross-language tests of the dany LCM types
// (tests/test_lcm_types.py), built from the lcm-gen C++ headers (header-only, lcm_coretypes.h).
//
//   lcm_vectors            prints one fixed message of every type, "<type> <hex bytes>" a line
//                          (the values are the test's VALUES, literal for literal)
//   lcm_vectors --recode   reads "<type> <hex bytes>" lines from stdin, decodes each message and
//                          prints it re-encoded the same way; a message that does not decode (another
//                          type's fingerprint, truncated, trailing bytes, bad hex, unknown type) gives
//                          "<type> error" and exit status 1 at the end
#include <dany/ankle_torque_t.hpp>
#include <dany/balance_command_t.hpp>
#include <dany/estop_t.hpp>
#include <dany/foot_force_t.hpp>
#include <dany/gait_state_t.hpp>
#include <dany/heartbeat_t.hpp>
#include <dany/joint_command_t.hpp>
#include <dany/joint_state_t.hpp>
#include <dany/leg_kinematics_t.hpp>
#include <dany/servo_pulse_t.hpp>
#include <dany/zmp_t.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Bytes = std::vector<std::uint8_t>;

template <class E, std::size_t N, class V>
void set(E (&field)[N], const V (&values)[N])
{
    for (std::size_t i = 0; i < N; ++i) field[i] = static_cast<E>(values[i]);
}

dany::ankle_torque_t make_ankle_torque_t()
{
    dany::ankle_torque_t m{};
    m.utime = INT64_C(1767225600000001);
    m.seq = INT64_C(17);
    m.source_utime = INT64_C(1767225599998001);
    m.theta = 0.0875;
    m.L = 0.2125;
    m.theta_dot = -0.34375;
    m.theta_ddot = 2.5;
    m.L_dot = -0.0078125;
    m.v = -0.073046875;
    m.edge_front = 0.05;
    m.edge_rear = 0.0703125;
    m.tau_toe_max = 1.625;
    m.tau_heel_min = -0.8125;
    m.tau_toe_max_approx = 1.59375;
    m.tau_heel_min_approx = -0.796875;
    m.tau_required = 0.4375;
    m.margin = 0.375;
    m.tipping = 0;
    m.lift_off = 1;
    m.singular = 0;
    return m;
}

dany::balance_command_t make_balance_command_t()
{
    dany::balance_command_t m{};
    m.utime = INT64_C(1767225600001002);
    m.seq = INT64_C(1002);
    m.source_utime = INT64_C(1767225600000002);
    m.M = -0.0523598775598299;
    m.e = 0.0125;
    m.de = -0.0015625;
    m.dU = -0.00390625;
    m.zmp_filtered = -0.0234375;
    return m;
}

dany::estop_t make_estop_t()
{
    dany::estop_t m{};
    m.utime = INT64_C(1767225600002003);
    m.seq = INT64_C(3);
    m.source_utime = INT64_C(1767225600002003);
    m.engaged = 1;
    m.reason = "Knie überlastet: left knee over-current";
    return m;
}

dany::foot_force_t make_foot_force_t()
{
    dany::foot_force_t m{};
    m.utime = INT64_C(1767225600003004);
    m.seq = INT64_C(4004);
    m.source_utime = INT64_C(1767225600002504);
    set(m.left, {3.25, 2.75, 1.5, 0.125});
    set(m.right, {4.5, -0.25, 6.0, 5.875});
    m.total = 23.75;
    m.left_valid = 1;
    m.right_valid = 0;
    return m;
}

dany::gait_state_t make_gait_state_t()
{
    dany::gait_state_t m{};
    m.utime = INT64_C(1767225600004005);
    m.seq = INT64_C(5005);
    m.source_utime = INT64_C(1767225600003005);
    m.phase = 2;
    m.support_leg = 2;
    m.step_index = -12345;
    m.zmp_ref_x = 0.03125;
    m.zmp_ref_y = -0.0475;
    set(m.left_target, {0.015, 0.0505, -0.195});
    set(m.right_target, {-0.015, -0.0505, -0.1875});
    m.waist_x = 0.4125;
    m.waist_y = -0.0175;
    m.done = 0;
    return m;
}

dany::heartbeat_t make_heartbeat_t()
{
    dany::heartbeat_t m{};
    m.utime = INT64_C(1767225600005006);
    m.seq = INT64_C(606);
    m.source_utime = INT64_C(1767225600005006);
    m.node = "servo_io";
    m.state = 2;
    m.steps = INT64_C(5000000123);
    m.fmu_time = 5000.000123;
    m.deadline_misses = INT64_C(42);
    m.decode_errors = INT64_C(7);
    m.stale_inputs = INT64_C(3);
    m.step_time_max = 0.000875;
    m.last_error = "input joint_command stale (12.5 ms > 10 ms)";
    return m;
}

dany::joint_command_t make_joint_command_t()
{
    dany::joint_command_t m{};
    m.utime = INT64_C(1767225600006007);
    m.seq = INT64_C(6007);
    m.source_utime = INT64_C(1767225600005507);
    set(m.position, {0.01, -0.35, 0.7, -0.345, -0.011, -0.02, -0.3, 0.65, -0.325, 0.021});
    set(m.velocity, {0.5, -1.25, 2.0, -0.75, 0.125, -0.5, 1.25, -2.25, 1.0, -0.125});
    return m;
}

dany::joint_state_t make_joint_state_t()
{
    dany::joint_state_t m{};
    m.utime = INT64_C(1767225600007008);
    m.seq = INT64_C(7008);
    m.source_utime = INT64_C(1767225600006508);
    set(m.position, {0.0105, -0.349, 0.6985, -0.3445, -0.0115, -0.0195, -0.2995, 0.6475, -0.3235, 0.0205});
    set(m.velocity, {0.49, -1.2, 1.95, -0.7, 0.12, -0.48, 1.2, -2.2, 0.98, -0.11});
    m.position_valid = 1;
    return m;
}

dany::leg_kinematics_t make_leg_kinematics_t()
{
    dany::leg_kinematics_t m{};
    m.utime = INT64_C(1767225600008009);
    m.seq = INT64_C(8009);
    m.source_utime = INT64_C(1767225600007009);
    set(m.left_foot, {0.012, 0.0505, -0.2});
    set(m.right_foot, {-0.011, -0.0495, -0.1985});
    set(m.com, {0.0035, -0.0042, 0.081});
    m.support_leg = 2;
    m.ankle_to_hip_x = -0.0125;
    m.ankle_to_hip_z = 0.1985;
    m.ankle_to_other_ankle_x = -0.0405;
    return m;
}

dany::servo_pulse_t make_servo_pulse_t()
{
    dany::servo_pulse_t m{};
    m.utime = INT64_C(1767225600009010);
    m.seq = INT64_C(9010);
    m.source_utime = INT64_C(1767225600008010);
    set(m.pulse, {1500, 1620, 2105, 1377, 1490, 0, 1380, 895, 1622, 1511});
    return m;
}

dany::zmp_t make_zmp_t()
{
    dany::zmp_t m{};
    m.utime = INT64_C(1767225600010011);
    m.seq = INT64_C(10011);
    m.source_utime = INT64_C(1767225600009511);
    m.world_x = 0.4212;
    m.world_y = -0.0312;
    m.ctrl_x = 0.0087;
    m.ctrl_y = -0.0298;
    m.support_x_min = 0.3575;
    m.support_x_max = 0.4775;
    m.support_y_min = -0.0825;
    m.support_y_max = 0.0125;
    m.margin = 0.0437;
    m.inside = 1;
    m.valid = 1;
    m.source = 1;
    return m;
}

std::string to_hex(const Bytes& bytes)
{
    static const char digits[] = "0123456789abcdef";
    std::string hex;
    hex.reserve(2 * bytes.size());
    for (std::uint8_t b : bytes) {
        hex.push_back(digits[b >> 4]);
        hex.push_back(digits[b & 0x0f]);
    }
    return hex;
}

int hex_digit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

std::optional<Bytes> from_hex(const std::string& hex)
{
    if (hex.size() % 2 != 0) return std::nullopt;
    Bytes bytes(hex.size() / 2);
    for (std::size_t i = 0; i < bytes.size(); ++i) {
        const int hi = hex_digit(hex[2 * i]), lo = hex_digit(hex[2 * i + 1]);
        if (hi < 0 || lo < 0) return std::nullopt;
        bytes[i] = static_cast<std::uint8_t>(hi << 4 | lo);
    }
    return bytes;
}

template <class T>
Bytes encode(const T& message)
{
    Bytes bytes(static_cast<std::size_t>(message.getEncodedSize()));
    const int n = message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    if (n != static_cast<int>(bytes.size())) {
        std::cerr << "lcm_vectors: encoding " << T::getTypeName() << " failed\n";
        std::exit(2);
    }
    return bytes;
}

// The message re-encoded, or nothing when `bytes` is not exactly one message of type T.
template <class T>
std::optional<Bytes> recode(const Bytes& bytes)
{
    static const std::uint8_t none = 0;
    T message{};
    const int n = message.decode(bytes.empty() ? &none : bytes.data(), 0, static_cast<int>(bytes.size()));
    if (n < 0 || n != static_cast<int>(bytes.size())) return std::nullopt;
    return encode(message);
}

struct Type {
    const char* name;
    Bytes (*vector)();
    std::optional<Bytes> (*recode)(const Bytes&);
};

template <class T, T (*make)()>
Type type()
{
    return {T::getTypeName(), [] { return encode(make()); }, &recode<T>};
}

const std::vector<Type>& types()
{
    static const std::vector<Type> all = {
        type<dany::ankle_torque_t, make_ankle_torque_t>(),
        type<dany::balance_command_t, make_balance_command_t>(),
        type<dany::estop_t, make_estop_t>(),
        type<dany::foot_force_t, make_foot_force_t>(),
        type<dany::gait_state_t, make_gait_state_t>(),
        type<dany::heartbeat_t, make_heartbeat_t>(),
        type<dany::joint_command_t, make_joint_command_t>(),
        type<dany::joint_state_t, make_joint_state_t>(),
        type<dany::leg_kinematics_t, make_leg_kinematics_t>(),
        type<dany::servo_pulse_t, make_servo_pulse_t>(),
        type<dany::zmp_t, make_zmp_t>(),
    };
    return all;
}

int print_vectors()
{
    for (const Type& t : types()) std::cout << t.name << ' ' << to_hex(t.vector()) << '\n';
    return 0;
}

int recode_stdin()
{
    int status = 0;
    std::string line;
    while (std::getline(std::cin, line)) {
        std::istringstream fields(line);
        std::string name, hex, rest;
        if (!(fields >> name)) continue;  // blank line
        fields >> hex;
        std::optional<Bytes> out;
        if (!(fields >> rest)) {
            const std::optional<Bytes> in = from_hex(hex);
            for (const Type& t : types())
                if (in && name == t.name) out = t.recode(*in);
        }
        if (out) {
            std::cout << name << ' ' << to_hex(*out) << '\n';
        } else {
            std::cout << name << " error\n";
            status = 1;
        }
    }
    return status;
}

}  // namespace

int main(int argc, char** argv)
{
    if (argc == 1) return print_vectors();
    if (argc == 2 && std::strcmp(argv[1], "--recode") == 0) return recode_stdin();
    std::cerr << "usage: lcm_vectors [--recode]\n"
                 "  prints one fixed message of every dany LCM type as \"<type> <hex>\" lines;\n"
                 "  --recode decodes such lines from stdin and prints them re-encoded\n";
    return 2;
}
