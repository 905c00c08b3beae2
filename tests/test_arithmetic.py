"""The run setting ``arithmetic``: "exact" (the default, the kernels' arithmetic as written) or
"fast" (the same loop compiled with LLVM's fast-math flags but nnan and ninf, and the fast |x|^(2/3)
of :mod:`hydroservo.fast_functions`).

What "fast" must keep: the same statuses where a run stops for a reason (non-finite values are
still seen), metrics within a millionth of "exact" for the linear baselines and within the
sliding mode's own sensitivity for FOFA, results that depend on nothing but the inputs (not on
the call, the threads or the segments), and a record that says how a result was computed."""

import json
import warnings

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.config import load_config
from hydroservo.simulation import dispatch, kernel
from hydroservo.simulation import streaming as engine

METRICS = ("max_abs_error", "rms_error", "max_abs_u", "u_total_variation_per_s")


def _both(plant, ctrl, ref, duration=None, **kw):
    return [hs.simulate(plant, ctrl, ref, duration, arithmetic=a, **kw) for a in ("exact", "fast")]


@pytest.mark.parametrize("plant, ctrl", [
    (hs.PlantParams(), hs.LOFC()),
    (hs.PlantParams(), hs.PID()),
    (hs.PlantParams(), hs.PIDFF()),
    (hs.ServoValvePlantParams(), hs.LOFC()),
], ids=["lofc", "pid", "pidff", "lofc-servo-valve"])
@pytest.mark.parametrize("ref", ["sine2", "p2p"])
def test_the_linear_baselines_agree_with_exact_arithmetic_to_a_millionth(plant, ctrl, ref):
    exact, fast = _both(plant, ctrl, ref)
    assert exact.status == fast.status == hs.Status.OK
    for name in METRICS:
        a, b = exact.metrics()[name], fast.metrics()[name]
        assert b == pytest.approx(a, rel=1e-6), name
    np.testing.assert_allclose(fast.y_meas, exact.y_meas, rtol=0, atol=1e-10)


@pytest.mark.parametrize("ref", ["sine2", "p2p", "sine1"])
def test_fofa_in_fast_arithmetic_differs_from_exact_only_as_a_sliding_mode_does(ref):
    """The sliding mode turns last-bit differences into another chattering sequence: the same
    accuracy, not the same samples. So the test asks that both complete, that their peak errors
    agree to a few per cent, and that the two differ at all (else the flags were not applied)."""
    exact, fast = _both(hs.PlantParams(), hs.FOFA(), ref)
    assert exact.status == fast.status == hs.Status.OK
    e, f = exact.metrics(), fast.metrics()
    assert f["max_abs_error"] == pytest.approx(e["max_abs_error"], rel=0.05)
    assert f["rms_error"] == pytest.approx(e["rms_error"], rel=0.10)
    assert f["max_abs_u"] == pytest.approx(e["max_abs_u"], rel=0.01)
    assert not np.array_equal(fast.u, exact.u)


@pytest.mark.parametrize("plant, ctrl, status", [
    (hs.PlantParams(), hs.FOFA.paper_literal(), hs.Status.THETA1_NONPOSITIVE),
    (hs.PlantParams(kt=0.05 * hs.PlantParams().kt), hs.PID(), hs.Status.LOST_TRACKING),
    (hs.PlantParams(), hs.LOFC(omega0=2e4), hs.Status.NONFINITE),
], ids=["theta1", "lost-tracking", "nonfinite"])
def test_fast_arithmetic_stops_a_run_for_the_same_reason(plant, ctrl, status):
    """nnan and ninf are not among the flags: a value that overflows is still non-finite, and
    the loop still stops there (with them, LLVM folds the isfinite checks to true)."""
    exact, fast = _both(plant, ctrl, "sine2")
    assert exact.status == fast.status == status
    assert fast.t_stop == pytest.approx(exact.t_stop, abs=0.01)


def test_a_fast_result_depends_only_on_its_inputs():
    """The same call twice, one run alone or in a batch on two threads, with noise: the same bits."""
    plants = [hs.PlantParams(), hs.PlantParams(m=400.0), hs.PlantParams(beta_e=1.5e8)]
    one = hs.simulate(plants[1], hs.FOFA(), "sine2", 2.0, seed=1, noise_std=1e-6, arithmetic="fast")
    again = hs.simulate(plants[1], hs.FOFA(), "sine2", 2.0, seed=1, noise_std=1e-6, arithmetic="fast")
    batch = hs.simulate_batch(plants, hs.FOFA(), "sine2", 2.0, seeds=range(3), noise_std=1e-6, keep="series",
                              threads=2, arithmetic="fast")
    np.testing.assert_array_equal(one.u, again.u)
    np.testing.assert_array_equal(batch[1].u, one.u)
    np.testing.assert_array_equal(batch.summaries[1], one.summary)


def test_a_streamed_fast_call_gives_the_whole_fast_call_bit_for_bit(monkeypatch):
    plants = [hs.PlantParams(), hs.PlantParams(m=45.0)]

    def batch():
        return hs.simulate_batch(plants, hs.FOFA(), "sine2", 15.0, dt=5e-5, arithmetic="fast")

    whole = batch()
    monkeypatch.setattr(engine, "STREAM_SAMPLES", 100_003)
    calls = []
    streamed_fn = engine.execute_streamed
    monkeypatch.setattr(engine, "execute_streamed", lambda *a, **k: calls.append(1) or streamed_fn(*a, **k))
    streamed = batch()
    assert calls, "the call was not streamed"
    np.testing.assert_array_equal(streamed.summaries, whole.summaries)
    exact = hs.simulate_batch(plants, hs.FOFA(), "sine2", 15.0, dt=5e-5)
    assert not np.array_equal(streamed.summaries, exact.summaries)  # the segments ran the fast loop


def test_the_record_says_which_arithmetic_computed_a_result():
    r = hs.simulate(hs.PlantParams(), hs.PID(), "sine2", 0.1, arithmetic="fast")
    assert r.arithmetic == "fast" and r.info()["arithmetic"] == "fast"
    assert hs.simulate(hs.PlantParams(), hs.PID(), "sine2", 0.1).info()["arithmetic"] == "exact"
    b = hs.simulate_batch(hs.PlantParams(), hs.PID(), "sine2", 0.1, seeds=range(2), keep="series", arithmetic="fast")
    assert b.info_of(1)["arithmetic"] == "fast" and b[0].arithmetic == "fast"


@pytest.mark.parametrize("value", ["quick", "FAST", 1, None])
def test_an_unknown_arithmetic_is_refused_naming_the_field(value):
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match="arithmetic"):
        hs.simulate(hs.PlantParams(), hs.PID(), "sine2", 0.1, arithmetic=value)
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match="arithmetic"):
        hs.simulate_batch(hs.PlantParams(), hs.PID(), "sine2", 0.1, arithmetic=value)
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match="RunSettings.arithmetic"):
        hs.RunSettings(arithmetic=value)


def test_a_scenario_and_a_config_file_carry_the_arithmetic(tmp_path):
    settings = hs.RunSettings(arithmetic="fast", duration=1.0)
    sc = hs.Scenario(hs.PlantParams(), hs.FOFA(), "sine2", settings)  # FOFA: fast and exact part in 1 s
    direct = hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 1.0, arithmetic="fast")
    exact = hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 1.0)
    assert not np.array_equal(direct.u, exact.u)
    np.testing.assert_array_equal(sc.simulate().u, direct.u)
    np.testing.assert_array_equal(sc.simulate_metrics().summaries[0], direct.summary)
    (outcome,) = hs.run_scenarios([sc])
    assert outcome.metrics["max_abs_error"] == direct.metrics()["max_abs_error"]
    path = tmp_path / "fast.toml"
    path.write_text('[simulation]\narithmetic = "fast"\n')
    cfg = load_config(path)
    assert cfg.simulation.run_settings().arithmetic == "fast"
    assert cfg.simulation.simulate_kwargs()["arithmetic"] == "fast"
    path.write_text('[simulation]\narithmetic = "quick"\n')
    with pytest.raises(hs.ConfigError, match="simulation.arithmetic = 'quick'"):
        load_config(path)


def test_the_command_line_runs_fast_arithmetic_into_its_own_folder(tmp_path, monkeypatch, capsys):
    from hydroservo.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["run", "--case", "sine2", "--controller", "pid", "--duration", "0.5", "--arithmetic", "fast",
                 "--no-figures"]) == 0
    out = tmp_path / "results" / "run-sine2-pid-default-T0.5-fast"
    assert json.loads((out / "metrics.json").read_text())["info"]["arithmetic"] == "fast"
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:  # argparse refuses a value not among the choices
        main(["run", "--case", "sine2", "--controller", "pid", "--arithmetic", "quick"])
    assert stop.value.code == 2 and "--arithmetic" in capsys.readouterr().err


def _kernels_the_loop_reaches() -> set:
    """Every numba kernel the loop reaches from the registered kernels and its own direct callees,
    by the global names that :func:`hydroservo.simulation.dispatch.kernel_callees` finds."""
    from numba.core.registry import CPUDispatcher

    seen: set = set()

    def walk(k):
        if isinstance(k, CPUDispatcher) and k not in seen:
            seen.add(k)
            for callee in dispatch.kernel_callees(k.py_func).values():
                walk(callee)

    for e in hs.registry.controllers().values():
        walk(e.init), walk(e.step)
    for e in hs.registry.plants().values():
        for k in (e.sample_step, e.outputs, e.check):
            walk(k)
    for callee in dispatch.kernel_callees(kernel.run_one.py_func).values():
        walk(callee)
    return seen


_LEAVES_EXACT = """
import sys
import warnings
sys.path.insert(0, {tests!r})
import hydroservo as hs
from hydroservo.simulation import kernel, noise
from test_arithmetic import _kernels_the_loop_reaches
hs.simulate(hs.PlantParams(), hs.PID(), "sine2", 0.05, noise_std=1e-6)  # what the Python layer calls
reached = _kernels_the_loop_reaches()
before = {{k: set(k.overloads) for k in reached}}
kernel.LOOPS["fast", True] = kernel._loops("fast", cached=False)  # compiled in this process
hs.simulate(hs.PlantParams(), hs.PID(), "sine2", 0.05, noise_std=1e-6, arithmetic="fast")
print(len(reached), sorted(k.py_func.__qualname__ for k in reached if set(k.overloads) != before[k]))
fast = []
for k in reached:
    for cres in k.overloads.values():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ir = cres.library.get_llvm_str()
        if not caught and " reassoc " in ir:  # caught: loaded from the on-disk cache, which keeps no IR
            fast.append(k.py_func.__qualname__)
print(sorted(fast))
state, spare = noise.seeded(5)
print([noise.standard_normal(state, spare) for _ in range(9)] == list(__import__("numpy").random.RandomState(5).standard_normal(9)))
"""


def test_a_fast_compilation_leaves_every_exact_kernel_exact():
    """numba compiles a kernel that sets no fastmath with the flags of the first caller that
    compiles it, and serves that compilation to every later caller and to the on-disk cache. So
    the fast loop must reach no original kernel. In a fresh process (whose kernels nothing has
    compiled or loaded yet): a fast loop compiled there compiles or loads no original kernel, no
    compilation of one holds a fast-math instruction, and the noise stream is still NumPy's."""
    import subprocess
    import sys
    from pathlib import Path

    code = _LEAVES_EXACT.format(tests=str(Path(__file__).parent))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True)
    first, fast, stream = out.stdout.splitlines()
    count, changed = first.split(" ", 1)
    assert int(count) > 40
    assert (changed, fast, stream) == ("[]", "[]", "True")


_FRESH_OR_CACHED = """
import hydroservo as hs
from hydroservo.simulation import kernel
r = hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 4.0, arithmetic="fast")
stats = kernel.LOOPS["fast", True].stats
print(repr(float(r.metrics()["max_abs_error"])), repr(float(r.u.sum())))
print(len(stats.cache_hits), len(stats.cache_misses))
"""


def test_a_fast_result_is_the_same_compiled_afresh_or_loaded_from_the_cache(tmp_path):
    """Two processes on one empty numba cache: the first compiles the fast loop, the second loads
    it. Before the fast run_one was inlined into run_many, the first ran run_one's own compilation
    and the second the copy inside run_many's, and FOFA's u parted at sample 75."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop("HYDROSERVO_KEEP_KERNEL_CACHE", None)
    outs = [subprocess.run([sys.executable, "-c", _FRESH_OR_CACHED], env=env, capture_output=True, text=True,
                           timeout=600, check=True).stdout for _ in range(2)]
    (first, compiled), (second, loaded) = (out.splitlines() for out in outs)
    assert compiled == "0 1" and loaded == "1 0"  # the first compiled the loop, the second loaded it
    assert first == second


def test_a_sweep_runs_in_the_arithmetic_it_declares(tmp_path):
    """``arithmetic`` is a key of [sweep]: every run's scenario carries it, it goes through the TOML
    text (so a store is resumed with the arithmetic it began with), and a bad value is refused."""
    from hydroservo.experiments.sweep import Sweep, parse_sweep

    sw = Sweep(name="fast", cases=("sine2",), controllers=("pid", "fofa"), duration=1.0, steady_window=0.2,
               seeds=1, arithmetic="fast")
    back = parse_sweep(sw.to_toml(), "fast.toml")
    assert back.arithmetic == "fast" and 'arithmetic = "fast"' in sw.to_toml()
    assert 'arithmetic' not in Sweep(name="exact", cases=("sine2",), controllers=("pid",)).to_toml()
    assert all(sw.scenario(sw.run(k)).settings.arithmetic == "fast" for k in range(sw.n_runs))
    hs.run_sweep(sw, tmp_path / "fast.sqlite")
    df = hs.load_sweep(tmp_path / "fast.sqlite").set_index("controller")
    fast, exact = (hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", 1.0, steady_window=0.2, arithmetic=a)
                   for a in ("fast", "exact"))
    assert fast.metrics()["rms_error"] != exact.metrics()["rms_error"]  # FOFA: the two part within 1 s
    assert df.loc["fofa", "rms_error"] == fast.metrics()["rms_error"]
    with pytest.raises(hs.ConfigError, match="arithmetic"):
        parse_sweep(sw.to_toml().replace('"fast"', '"quick"'), "bad.toml")
    exact = parse_sweep(sw.to_toml().replace('arithmetic = "fast"\n', ""), "exact.toml")
    with pytest.raises(hs.ConfigError, match="text differs"):
        hs.run_sweep(exact, tmp_path / "fast.sqlite", resume=True)
