"""The master algorithm against hand-derived sequences, on the test FMUs of "other tools"."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cosim_helpers import read_result, run_scenario, write_scenario

H = 0.1


def chain(tmp_path: Path, algorithm: str, order: str = "") -> Path:
    # constant 1 -> g1 (y = 2u) -> integ (x += h u) -> g2 (y = 3u + 1); listed backwards on purpose
    return write_scenario(tmp_path, f"""
        [simulation]
        stop = 0.5
        step = 0.1
        algorithm = "{algorithm}"
        {order}
        [fmus.g2]
        path = "@TEST_FMUS@/gain.fmu"
        parameters = {{ k = 3.0, b = 1.0 }}
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        [fmus.g1]
        path = "@TEST_FMUS@/gain.fmu"
        parameters = {{ k = 2.0 }}

        [[connections]]
        from = "g1.y"
        to = "integ.u"
        [[connections]]
        from = "integ.x"
        to = "g2.u"
        [[inputs]]
        to = "g1.u"
        value = 1.0
        """)


def test_gauss_seidel_chain_in_dependency_order(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = run_scenario(chain(tmp_path, "gauss-seidel"), capsys=capsys)
    assert run.code == 0, run.stderr
    assert "(g1, integ, g2)" in run.stdout  # topological order, not listing order
    r = run.result()
    assert r.names == ["time", "g2.y", "integ.x", "g1.y"]  # columns: every output, in listing order
    assert r.time == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]  # k / 10, exactly the decimal times
    # Each FMU sees the outputs of those before it from the same macro step: x_k = 0.2 k, y2 = 3 x_k + 1.
    assert r["integ.x"] == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    assert r["g2.y"] == pytest.approx([1.0, 1.6, 2.2, 2.8, 3.4, 4.0])
    assert r["g1.y"] == [2.0] * 6


def test_jacobi_chain_lags_one_step_per_connection(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = run_scenario(chain(tmp_path, "jacobi"), capsys=capsys)
    assert run.code == 0, run.stderr
    r = run.result()
    # g2 reads x from the previous communication point: y2(t_k+1) = 3 x_k + 1.
    assert r["integ.x"] == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    assert r["g2.y"] == pytest.approx([1.0, 1.0, 1.6, 2.2, 2.8, 3.4])


def test_explicit_gauss_seidel_order(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = run_scenario(chain(tmp_path, "gauss-seidel", 'order = ["g2", "integ", "g1"]'), capsys=capsys)
    assert run.code == 0, run.stderr
    # g2 now steps before the integrator, so it sees x of the previous point, like Jacobi.
    assert run.result()["g2.y"] == pytest.approx([1.0, 1.0, 1.6, 2.2, 2.8, 3.4])


def feedback(tmp_path: Path, algorithm: str) -> Path:
    # x' = -x through a gain of -1, x0 = 1 (a cycle: broken by listing order)
    return write_scenario(tmp_path, f"""
        [simulation]
        stop = 0.5
        step = 0.1
        algorithm = "{algorithm}"
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        parameters = {{ x0 = 1.0 }}
        [fmus.gain]
        path = "@TEST_FMUS@/gain.fmu"
        parameters = {{ k = -1.0 }}
        [[connections]]
        from = "integ.x"
        to = "gain.u"
        [[connections]]
        from = "gain.y"
        to = "integ.u"
        """)


def test_feedback_loop_gauss_seidel(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(feedback(tmp_path, "gauss-seidel"), capsys=capsys).result()
    # x_k+1 = x_k + h y_k with y_k = -x_k (the gain saw x_k in the same macro step): x_k = 0.9^k
    assert r["integ.x"] == pytest.approx([1.0, 0.9, 0.81, 0.729, 0.6561, 0.59049])
    assert r["gain.y"] == pytest.approx([-1.0, -0.9, -0.81, -0.729, -0.6561, -0.59049])


def test_feedback_loop_jacobi(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(feedback(tmp_path, "jacobi"), capsys=capsys).result()
    # x_k+1 = x_k - h x_k-1 (the gain's output lags one step)
    assert r["integ.x"] == pytest.approx([1.0, 0.9, 0.8, 0.71, 0.63, 0.559])
    assert r["gain.y"] == pytest.approx([-1.0, -1.0, -0.9, -0.8, -0.71, -0.63])


def feedthrough_pair(tmp_path: Path, algorithm: str) -> Path:
    # a: y = 0.5 u + 1, b: y = 2 u, each feeding the other (both direct feedthrough)
    return write_scenario(tmp_path, f"""
        [simulation]
        stop = 0.4
        step = 0.1
        algorithm = "{algorithm}"
        [fmus.a]
        path = "@TEST_FMUS@/gain.fmu"
        parameters = {{ k = 0.5, b = 1.0 }}
        [fmus.b]
        path = "@TEST_FMUS@/gain.fmu"
        parameters = {{ k = 2.0 }}
        [[connections]]
        from = "a.y"
        to = "b.u"
        [[connections]]
        from = "b.y"
        to = "a.u"
        [record]
        signals = ["a.*", "b.*", "a.k"]
        """)


def test_direct_feedthrough_pair_gauss_seidel(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(feedthrough_pair(tmp_path, "gauss-seidel"), capsys=capsys).result()
    # t0: a.u = 0 (b's start), a.y = 1; b.u = 1, b.y = 2. Then each step: a.u = b.y, a.y = a.u/2 + 1, b.y = 2 a.y.
    assert r["a.y"] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert r["b.y"] == [2.0, 4.0, 6.0, 8.0, 10.0]
    assert r["a.u"] == [0.0, 2.0, 4.0, 6.0, 8.0]  # inputs as last set
    assert r["b.u"] == [1.0, 2.0, 3.0, 4.0, 5.0]
    # Patterns record signals; a parameter is recorded when named exactly.
    assert r.names[1:] == ["a.u", "a.y", "b.u", "b.y", "a.k"]
    assert r["a.k"] == [0.5] * 5


def test_direct_feedthrough_pair_jacobi(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(feedthrough_pair(tmp_path, "jacobi"), capsys=capsys).result()
    # Both read the previous point: a.y' = b.y/2 + 1, b.y' = 2 a.y.
    assert r["a.y"] == [1.0, 2.0, 2.0, 3.0, 3.0]
    assert r["b.y"] == [2.0, 2.0, 4.0, 4.0, 6.0]


def discrete(tmp_path: Path, algorithm: str, extra: str = "") -> Path:
    return write_scenario(tmp_path, f"""
        [simulation]
        stop = 0.5
        step = 0.1
        algorithm = "{algorithm}"
        [fmus.counter]
        path = "@TEST_FMUS@/counter.fmu"
        [fmus.toggle]
        path = "@TEST_FMUS@/toggle.fmu"
        [[connections]]
        from = "counter.count"
        to = "toggle.n"
        [[connections]]
        from = "counter.odd"
        to = "toggle.in"
        {extra}
        """)


def test_integer_and_boolean_connections(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = run_scenario(discrete(tmp_path, "gauss-seidel"), capsys=capsys)
    assert run.code == 0, run.stderr
    assert "unconnected inputs keep their start values: counter.increment, counter.enable" in run.stderr
    r = run.result()
    assert r["counter.count"] == [0, 1, 2, 3, 4, 5]
    assert r["counter.odd"] == [0, 1, 0, 1, 0, 1]
    assert r["toggle.twice"] == [0, 2, 4, 6, 8, 10]
    assert r["toggle.out"] == [1, 0, 1, 0, 1, 0]
    text = run.csv.read_text().splitlines()
    assert text[0] == '"time","counter.count","counter.odd","toggle.out","toggle.twice"'
    assert text[2] == "0.1,1,1,0,2"  # whole numbers and Booleans as 0/1


def test_integer_and_boolean_jacobi(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(discrete(tmp_path, "jacobi"), capsys=capsys).result()
    assert r["toggle.twice"] == [0, 0, 2, 4, 6, 8]
    assert r["toggle.out"] == [1, 1, 0, 1, 0, 1]


def test_integer_and_boolean_external_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    extra = """
        [[inputs]]
        to = "counter.increment"
        value = 3
        [[inputs]]
        to = "counter.enable"
        value = true
        """
    run = run_scenario(discrete(tmp_path, "gauss-seidel", extra), capsys=capsys)
    assert "warning" not in run.stderr
    assert run.result()["counter.count"] == [0, 3, 6, 9, 12, 15]
    run = run_scenario(discrete(tmp_path, "gauss-seidel", extra), "--set", "counter.enable=false", capsys=capsys)
    assert run.result()["counter.count"] == [0] * 6


def multirate(tmp_path: Path, algorithm: str) -> Path:
    (tmp_path / "u.csv").write_text("time,slow.u\n0,1\n1,11\n")  # u = 10 t + 1
    return write_scenario(tmp_path, f"""
        [simulation]
        stop = 1.0
        step = 0.1
        algorithm = "{algorithm}"
        [fmus.slow]
        path = "@TEST_FMUS@/sampler.fmu"
        decimation = 3
        [fmus.fast]
        path = "@TEST_FMUS@/sampler.fmu"
        [[connections]]
        from = "slow.u_seen"
        to = "fast.u"
        [[inputs]]
        csv = "u.csv"
        [record]
        signals = ["slow.*", "fast.u_seen", "fast.steps"]
        """)


def test_multirate_steps_holds_and_samples(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = run_scenario(multirate(tmp_path, "gauss-seidel"), capsys=capsys)
    assert run.code == 0, run.stderr
    r = run.result()
    assert len(r.rows) == 11
    # slow steps at ticks 0, 3, 6, 9 over 0.3 s, its last step cut at stop; its outputs change at its
    # own communication points (0.3, 0.6, 0.9, 1.0) and hold in between.
    assert r["slow.steps"] == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 4]
    assert r["slow.h"] == pytest.approx([0, 0, 0, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.1])
    assert r["slow.t_start"] == pytest.approx([0, 0, 0, 0, 0, 0, 0.3, 0.3, 0.3, 0.6, 0.9])
    assert r["slow.time"] == pytest.approx([0, 0, 0, 0.3, 0.3, 0.3, 0.6, 0.6, 0.6, 0.9, 1.0])
    # its input is set at its steps only, in Gauss-Seidel from the table at the end of each step:
    # u(0.3) = 4, u(0.6) = 7, u(0.9) = 10, u(1.0) = 11
    assert r["slow.u_seen"] == pytest.approx([0, 0, 0, 4, 4, 4, 7, 7, 7, 10, 11])
    assert r["slow.u"] == pytest.approx([1, 4, 4, 4, 7, 7, 7, 10, 10, 10, 11])  # as last set; u(0) at t0
    # the fast FMU steps every tick and, after slow in Gauss-Seidel order, sees its new outputs at once
    assert r["fast.steps"] == list(range(11))
    assert r["fast.u_seen"] == pytest.approx(r["slow.u_seen"])


def test_multirate_jacobi(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(multirate(tmp_path, "jacobi"), capsys=capsys).result()
    # Jacobi samples the table at the start of each step: u(0) = 1, u(0.3) = 4, u(0.6) = 7, u(0.9) = 10
    assert r["slow.u_seen"] == pytest.approx([0, 0, 0, 1, 1, 1, 4, 4, 4, 7, 10])
    # Jacobi: the fast FMU reads the slow outputs of the previous point, one step later
    assert r["fast.u_seen"] == pytest.approx([0, 0, 0, 0, 1, 1, 1, 4, 4, 4, 7])


def interpolation(tmp_path: Path, algorithm: str) -> Path:
    (tmp_path / "table.csv").write_text("t,position\n0.0,0\n0.2,1\n0.2,3\n0.4,5\n")
    return write_scenario(tmp_path, f"""
        [simulation]
        stop = 0.6
        step = 0.1
        algorithm = "{algorithm}"
        [fmus.s]
        path = "@TEST_FMUS@/sampler.fmu"
        [[inputs]]
        csv = "table.csv"
        columns = {{ position = "s.u" }}
        [record]
        signals = ["s.*"]
        """)


def test_csv_input_interpolation_at_and_between_points(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(interpolation(tmp_path, "gauss-seidel"), capsys=capsys).result()
    # Gauss-Seidel: the row at t holds u(t): u(0) = 0, u(0.1) = 0.5 (between points), u(0.2) = 3 (a
    # repeated time is a step: at the point, the later value), u(0.3) = 4, u(0.4) = 5 (the last
    # point), held beyond it.
    assert r["s.u"] == pytest.approx([0, 0.5, 3, 4, 5, 5, 5])
    assert r["s.u_seen"] == pytest.approx([0, 0.5, 3, 4, 5, 5, 5])  # what the FMU saw in each step


def test_csv_input_jacobi_samples_at_the_step_start(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    r = run_scenario(interpolation(tmp_path, "jacobi"), capsys=capsys).result()
    assert r["s.u_seen"] == pytest.approx([0, 0, 0.5, 3, 4, 5, 5])


def test_early_end_by_an_fmu(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.1
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        [fmus.stopper]
        path = "@TEST_FMUS@/stopper.fmu"
        parameters = { t_stop = 0.45 }
        [[inputs]]
        to = "integ.u"
        value = 1.0
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0
    assert "ended early by FMU 'stopper' at t=0.45 s" in run.stdout
    r = run.result()
    assert r.time == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.45])  # the last row where it ended
    assert r["stopper.time"][-1] == pytest.approx(0.45)
    assert r["stopper.steps"] == [0, 1, 2, 3, 4, 4]


def test_early_end_on_a_communication_point_adds_no_duplicate_row(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.1
        [fmus.stopper]
        path = "@TEST_FMUS@/stopper.fmu"
        parameters = { t_stop = 0.5 }
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0
    assert run.result().time == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])


def test_early_end_jacobi(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.1
        algorithm = "jacobi"
        [fmus.stopper]
        path = "@TEST_FMUS@/stopper.fmu"
        parameters = { t_stop = 0.25 }
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        [[inputs]]
        to = "integ.u"
        value = 1.0
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0 and "ended early by FMU 'stopper' at t=0.25 s" in run.stdout
    assert run.result().time == pytest.approx([0.0, 0.1, 0.2, 0.25])


def test_discard_partway_is_completed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 0.5
        step = 0.1
        [fmus.d]
        path = "@TEST_FMUS@/discarder.fmu"
        parameters = { t_discard = 0.25 }
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0, run.stderr
    assert "FMU 'd' fmi2Discard: step from t=0.2 discarded at t=0.25" in run.stderr
    r = run.result()
    assert r["d.time"] == pytest.approx(r.time)  # the step 0.2 -> 0.3 was completed from 0.25
    assert r["d.discards"] == [0, 0, 0, 1, 1, 1]


def test_discard_without_progress_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 0.5
        step = 0.1
        [fmus.d]
        path = "@TEST_FMUS@/discarder.fmu"
        parameters = { t_discard = 0.25, stall = true }
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 3
    assert run.stderr.splitlines()[-1] == ("error: FMU 'd' returned fmi2Discard from fmi2DoStep at t=0.2 s "
                                           "without progress: stalled at t=0.2")
    assert run.result().time == pytest.approx([0.0, 0.1, 0.2])


def test_fmu_error_names_fmu_time_status_and_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.1
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        [fmus.failer]
        path = "@TEST_FMUS@/failer.fmu"
        parameters = { t_fail = 0.45 }
        [[inputs]]
        to = "integ.u"
        value = 1.0
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 3
    assert run.stderr.strip().splitlines()[-1] == (
        "error: FMU 'failer' returned fmi2Error from fmi2DoStep at t=0.4 s: solver diverged (t_fail=0.45 reached)")
    assert "partial results up to t=0.4 s" in run.stdout
    r = run.result()  # complete rows up to the failure
    assert r.time == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert r["integ.x"] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])


def test_results_are_flushed_in_blocks_up_to_a_failure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 5.0
        step = 0.001
        [fmus.failer]
        path = "@TEST_FMUS@/failer.fmu"
        parameters = { t_fail = 2.5005 }
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 3
    r = run.result()
    assert len(r.rows) == 2501  # more than one block of rows
    assert r.time[-1] == 2.5 and r["failer.time"][-1] == pytest.approx(2.5)


def test_robot_parameters_then_inline_then_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                        robot_params: dict[str, float]) -> None:
    from tests.conftest import DEFAULT_ROBOT, FMU_DIR

    kinematics = FMU_DIR / "kinematics.fmu"
    if not kinematics.is_file():
        pytest.skip("build/fmus/kinematics.fmu is not built")

    def scenario(inline: str) -> Path:
        return write_scenario(tmp_path, f"""
            [simulation]
            stop = 0.02
            step = 0.01
            [fmus.kinematics]
            path = "{kinematics.as_posix()}"
            robot = "{DEFAULT_ROBOT.as_posix()}"
            {inline}
            [record]
            signals = ["kinematics.left.hip.y", "kinematics.robot.hip_offset", "kinematics.left.foot.*"]
            """)

    run = run_scenario(scenario(""), capsys=capsys)
    assert run.code == 0, run.stderr
    assert "unconnected inputs keep their start values: kinematics.left.hip_roll" in run.stderr
    r = run.result()
    assert r["kinematics.robot.hip_offset"] == [robot_params["robot.hip_offset"]] * 3
    assert r["kinematics.left.hip.y"][0] == pytest.approx(robot_params["robot.hip_offset"])

    inline = 'parameters = { "robot.hip_offset" = 0.08 }'
    assert run_scenario(scenario(inline), capsys=capsys).result()["kinematics.robot.hip_offset"] == [0.08] * 3
    run = run_scenario(scenario(inline), "--set", "kinematics.robot.hip_offset=0.1", capsys=capsys)
    r = run.result()
    assert r["kinematics.robot.hip_offset"] == [0.1] * 3
    assert r["kinematics.left.hip.y"][0] == pytest.approx(0.1)


def test_squat_scenario_with_the_kinematics_fmu(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tests.conftest import FMU_DIR, ROOT

    if not (FMU_DIR / "kinematics.fmu").is_file():
        pytest.skip("build/fmus/kinematics.fmu is not built")
    from orchestrator.cli import main

    assert main(["run", str(ROOT / "scenarios" / "squat.toml"), "-o", str(tmp_path)]) == 0
    out = capsys.readouterr()
    assert "warning" not in out.err
    r = read_result(tmp_path / "squat.csv")
    assert r.time[0] == 0.0 and r.time[-1] == 4.0 and len(r.rows) == 401
    knee = r["kinematics.left.knee"]
    assert min(knee) < 0 and knee[0] == 0.0  # the table drives the joints


def test_decimations_with_a_long_common_period_and_a_cut_last_step(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    # lcm(67, 71) = 4757 ticks is more than the master caches plans for: it plans tick by tick.
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 0.5
        step = 0.001
        [fmus.a]
        path = "@TEST_FMUS@/sampler.fmu"
        decimation = 67
        [fmus.b]
        path = "@TEST_FMUS@/sampler.fmu"
        decimation = 71
        [fmus.c]
        path = "@TEST_FMUS@/sampler.fmu"
        decimation = 1000
        [record]
        signals = ["*.steps", "*.h", "*.t_start"]
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0, run.stderr
    r = run.result()
    assert len(r.rows) == 501
    assert r["a.steps"][-1] == 8 and r["a.t_start"][-1] == pytest.approx(0.469)
    assert r["a.h"][-1] == pytest.approx(0.031)  # 500 - 7 * 67 ticks
    assert r["a.steps"][67] == 1 and r["a.steps"][66] == 0  # visible at its own communication point
    assert r["b.steps"][-1] == 8 and r["b.h"][-1] == pytest.approx(0.003)
    assert r["c.steps"] == [0] * 500 + [1] and r["c.h"][-1] == pytest.approx(0.5)  # one step, cut at stop


def test_log_messages_are_told_apart_by_fmu(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 0.5
        step = 0.1
        [fmus.d1]
        path = "@TEST_FMUS@/discarder.fmu"
        parameters = { t_discard = 0.25 }
        [fmus.d2]
        path = "@TEST_FMUS@/discarder.fmu"
        parameters = { t_discard = 0.15 }
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0
    assert run.stderr.splitlines() == ["FMU 'd2' fmi2Discard: step from t=0.1 discarded at t=0.15",
                                       "FMU 'd1' fmi2Discard: step from t=0.2 discarded at t=0.25"]
    # fmpy keeps a single global logger for its message formatting: after a run it must still
    # point at a live callback, or FMUs that fmpy itself runs would crash the process.
    from fmpy import simulate_fmu

    from tests.conftest import TEST_FMU_DIR

    r = simulate_fmu(str(TEST_FMU_DIR / "stopper.fmu"), stop_time=1.0, output_interval=0.1)
    assert r["time"][-1] == pytest.approx(0.5)


def test_record_interval_keeps_every_nth_point_and_the_last(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.1
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        [[inputs]]
        to = "integ.u"
        value = 1.0
        [record]
        signals = ["integ.x"]
        interval = 0.3
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 0, run.stderr
    r = run.result()
    assert r.time == pytest.approx([0.0, 0.3, 0.6, 0.9, 1.0])  # t0, every 3rd step, and the stop time
    assert r["integ.x"] == pytest.approx([0.0, 0.3, 0.6, 0.9, 1.0])  # x = t for u = 1


def test_record_interval_must_be_a_multiple_of_the_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_scenario(tmp_path, """
        [simulation]
        stop = 1.0
        step = 0.1
        [fmus.integ]
        path = "@TEST_FMUS@/integrator.fmu"
        [record]
        interval = 0.25
        """)
    run = run_scenario(path, capsys=capsys)
    assert run.code == 2
    assert run.stderr.endswith("record.interval: must be a positive whole multiple of simulation.step (0.1 s), "
                               "got 0.25\n")
