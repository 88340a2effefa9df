#include "model_description.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>

namespace dany::fmu {

namespace {

// SI units the components use: exponents of kg, m, s, A, K, mol, cd, rad, and a factor.
struct UnitDef {
  std::array<int, 8> exponents;
  double factor = 1;
};
const std::map<std::string, UnitDef>& known_units() {
  static const std::map<std::string, UnitDef> units = {
      {"kg", {{1, 0, 0, 0, 0, 0, 0, 0}}},
      {"m", {{0, 1, 0, 0, 0, 0, 0, 0}}},
      {"mm", {{0, 1, 0, 0, 0, 0, 0, 0}, 1e-3}},
      {"s", {{0, 0, 1, 0, 0, 0, 0, 0}}},
      {"1/m", {{0, -1, 0, 0, 0, 0, 0, 0}}},
      {"us", {{0, 0, 1, 0, 0, 0, 0, 0}, 1e-6}},  // servo pulse widths (Integer variables carry no unit in FMI 2.0)
      {"us/rad", {{0, 0, 1, 0, 0, 0, 0, -1}, 1e-6}},
      {"Hz", {{0, 0, -1, 0, 0, 0, 0, 0}}},
      {"A", {{0, 0, 0, 1, 0, 0, 0, 0}}},
      {"rad", {{0, 0, 0, 0, 0, 0, 0, 1}}},
      {"deg", {{0, 0, 0, 0, 0, 0, 0, 1}, 0.017453292519943295}},
      {"m/s", {{0, 1, -1, 0, 0, 0, 0, 0}}},
      {"m/s2", {{0, 1, -2, 0, 0, 0, 0, 0}}},
      {"rad/s", {{0, 0, -1, 0, 0, 0, 0, 1}}},
      {"rad/s2", {{0, 0, -2, 0, 0, 0, 0, 1}}},
      {"N", {{1, 1, -2, 0, 0, 0, 0, 0}}},
      {"N.m", {{1, 2, -2, 0, 0, 0, 0, 0}}},
      {"N.m/rad", {{1, 2, -2, 0, 0, 0, 0, -1}}},
      {"N.m.s/rad", {{1, 2, -1, 0, 0, 0, 0, -1}}},
      {"kg.m2", {{1, 2, 0, 0, 0, 0, 0, 0}}},
      {"W", {{1, 2, -3, 0, 0, 0, 0, 0}}},
      {"V", {{1, 2, -3, -1, 0, 0, 0, 0}}},
      {"Ohm", {{1, 2, -3, -2, 0, 0, 0, 0}}},
  };
  return units;
}

std::string escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      case '\n': out += "&#10;"; break;
      default: out += c;
    }
  }
  return out;
}

// The shortest text that reads back as exactly the same double.
std::string real_text(double x) {
  if (!std::isfinite(x)) throw std::logic_error("non-finite value in the model description");
  std::array<char, 32> buf{};
  auto result = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  return std::string(buf.data(), result.ptr);
}

const char* causality_text(Causality c) {
  switch (c) {
    case Causality::Parameter: return "parameter";
    case Causality::CalculatedParameter: return "calculatedParameter";
    case Causality::Input: return "input";
    case Causality::Output: return "output";
    case Causality::Local: return "local";
  }
  return "local";
}

const char* variability_text(Variability v) {
  switch (v) {
    case Variability::Fixed: return "fixed";
    case Variability::Tunable: return "tunable";
    case Variability::Discrete: return "discrete";
    case Variability::Continuous: return "continuous";
  }
  return "continuous";
}

const char* type_text(Type t) {
  switch (t) {
    case Type::Real: return "Real";
    case Type::Integer: return "Integer";
    case Type::Boolean: return "Boolean";
    case Type::String: return "String";
  }
  return "Real";
}

std::string start_text(const Variable& v) {
  switch (v.type) {
    case Type::Real: return real_text(*v.real);
    case Type::Integer: return std::to_string(*v.integer);
    case Type::Boolean: return *v.boolean ? "true" : "false";
    case Type::String: return escape(*v.string);
  }
  return "";
}

bool is_initial_unknown(const Variable& v) {
  return v.causality == Causality::CalculatedParameter ||
         (v.causality == Causality::Output && v.initial != Initial::Exact);
}

void write_units(std::ostream& x, const VariableTable& table) {
  std::map<std::string, UnitDef> used;
  for (const Variable& v : table.variables()) {
    if (v.unit.empty()) continue;
    auto it = known_units().find(v.unit);
    if (it == known_units().end()) {
      throw std::logic_error("variable '" + v.name + "' has the unit '" + v.unit +
                             "', which is not in the adapter's unit table (fmus/common/src/model_description.cpp)");
    }
    used.insert(*it);
  }
  if (used.empty()) return;
  static const char* base[] = {"kg", "m", "s", "A", "K", "mol", "cd", "rad"};
  x << "  <UnitDefinitions>\n";
  for (const auto& [name, def] : used) {
    x << "    <Unit name=\"" << escape(name) << "\">\n      <BaseUnit";
    for (int i = 0; i < 8; ++i) {
      if (def.exponents[i] != 0) x << ' ' << base[i] << "=\"" << def.exponents[i] << '"';
    }
    if (def.factor != 1) x << " factor=\"" << real_text(def.factor) << '"';
    x << "/>\n    </Unit>\n";
  }
  x << "  </UnitDefinitions>\n";
}

void write_variables(std::ostream& x, const VariableTable& table) {
  x << "  <ModelVariables>\n";
  int vr = 0;
  for (const Variable& v : table.variables()) {
    x << "    <!-- index " << vr + 1 << " -->\n";
    x << "    <ScalarVariable name=\"" << escape(v.name) << "\" valueReference=\"" << vr++ << '"';
    if (!v.description.empty()) x << " description=\"" << escape(v.description) << '"';
    x << " causality=\"" << causality_text(v.causality) << "\" variability=\"" << variability_text(v.variability) << '"';
    if (v.initial == Initial::Exact && (v.causality == Causality::Output || v.causality == Causality::Local)) {
      x << " initial=\"exact\"";
    }
    x << ">\n      <" << type_text(v.type);
    if (v.type == Type::Real && !v.unit.empty()) x << " unit=\"" << escape(v.unit) << '"';
    if (v.has_start()) x << " start=\"" << start_text(v) << '"';
    x << "/>\n    </ScalarVariable>\n";
  }
  x << "  </ModelVariables>\n";
}

void write_structure(std::ostream& x, const VariableTable& table) {
  std::map<std::string, int> index;
  for (const Variable& v : table.variables()) index[v.name] = static_cast<int>(index.size()) + 1;
  std::ostringstream outputs, initial;
  for (const Variable& v : table.variables()) {
    if (v.causality == Causality::Output) {
      outputs << "      <Unknown index=\"" << index[v.name] << '"';
      if (v.dependencies) {
        outputs << " dependencies=\"";
        for (size_t i = 0; i < v.dependencies->size(); ++i) outputs << (i ? " " : "") << index[(*v.dependencies)[i]];
        outputs << '"';
      }
      outputs << "/>\n";
    }
    if (is_initial_unknown(v)) initial << "      <Unknown index=\"" << index[v.name] << "\"/>\n";
  }
  x << "  <ModelStructure>\n";
  if (!outputs.str().empty()) x << "    <Outputs>\n" << outputs.str() << "    </Outputs>\n";
  if (!initial.str().empty()) x << "    <InitialUnknowns>\n" << initial.str() << "    </InitialUnknowns>\n";
  x << "  </ModelStructure>\n";
}

// FNV-1a, 64 bit, from a given offset basis.
std::uint64_t fnv1a(const std::string& s, std::uint64_t h) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace

DeclaredModel declare_model(const ModelInfo& info) {
  DeclaredModel d{info.create(), VariableTable{}};
  d.model->declare(d.table);
  d.table.check();
  return d;
}

std::string model_description_xml(const ModelInfo& info, const VariableTable& table, const std::string& guid) {
  std::ostringstream x;
  const bool copyable = info.copy_to != nullptr;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<!-- Generated by dany from the variable table of " << escape(info.model_identifier) << ". Do not edit. -->\n"
    << "<fmiModelDescription\n"
    << "  fmiVersion=\"2.0\"\n"
    << "  modelName=\"" << escape(info.model_identifier) << "\"\n"
    << "  guid=\"" << escape(guid) << "\"\n"
    << "  description=\"" << escape(info.description) << "\"\n"
    << "  generationTool=\"dany\"\n"
    << "  variableNamingConvention=\"structured\"\n"
    << "  numberOfEventIndicators=\"0\">\n"
    << "  <CoSimulation\n"
    << "    modelIdentifier=\"" << escape(info.model_identifier) << "\"\n"
    << "    canHandleVariableCommunicationStepSize=\"" << (table.variable_steps() ? "true" : "false") << "\"\n"
    << "    canInterpolateInputs=\"false\"\n"
    << "    maxOutputDerivativeOrder=\"0\"\n"
    << "    canRunAsynchronuously=\"false\"\n"
    << "    canBeInstantiatedOnlyOncePerProcess=\"false\"\n"
    << "    canNotUseMemoryManagementFunctions=\"true\"\n"
    << "    canGetAndSetFMUstate=\"" << (copyable ? "true" : "false") << "\"\n"
    << "    canSerializeFMUstate=\"false\"\n"
    << "    providesDirectionalDerivative=\"false\"/>\n";
  write_units(x, table);
  x << "  <LogCategories>\n"
    << "    <Category name=\"logStatusError\" description=\"errors (on unless switched off)\"/>\n"
    << "    <Category name=\"logStatusWarning\" description=\"warnings\"/>\n"
    << "    <Category name=\"logAll\" description=\"every fmi2 call and model information\"/>\n"
    << "  </LogCategories>\n";
  if (const auto& e = table.experiment()) {
    x << "  <DefaultExperiment startTime=\"" << real_text(e->start_time) << "\" stopTime=\"" << real_text(e->stop_time)
      << "\" stepSize=\"" << real_text(e->step_size) << '"';
    if (e->tolerance > 0) x << " tolerance=\"" << real_text(e->tolerance) << '"';
    x << "/>\n";
  }
  write_variables(x, table);
  write_structure(x, table);
  x << "</fmiModelDescription>\n";
  return x.str();
}

std::string model_guid(const ModelInfo& info) {
  const DeclaredModel d = declare_model(info);
  const std::string text = model_description_xml(info, d.table, "");
  const std::uint64_t a = fnv1a(text, 0xcbf29ce484222325ULL);
  const std::uint64_t b = fnv1a(text, a ^ 0x9e3779b97f4a7c15ULL);
  char buf[40];
  std::snprintf(buf, sizeof buf, "{%08x-%04x-%04x-%04x-%012llx}", static_cast<unsigned>(a >> 32),
                static_cast<unsigned>((a >> 16) & 0xffff), static_cast<unsigned>(a & 0xffff),
                static_cast<unsigned>(b >> 48), static_cast<unsigned long long>(b & 0xffffffffffffULL));
  return buf;
}

}  // namespace dany::fmu
