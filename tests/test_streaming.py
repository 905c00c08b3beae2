"""A long metrics-only call is computed segment by segment (streaming.execute_streamed): the
same metrics, status and stop times as the whole run at once, bit for bit, with one segment's
inputs in memory."""

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.simulation import streaming as engine

# a run of 300,000 samples: past the smallest segment sizes below, still quick
DT, DURATION = 5e-5, 15.0


def _batch(plant, ctrl, ref, **kw):
    plants = [plant, plant.replace(m=45.0), plant.replace(m=400.0)]
    return hs.simulate_batch(plants, ctrl, ref, DURATION, dt=DT, seeds=range(3), **kw)


@pytest.mark.parametrize("plant, ctrl, ref", [
    (hs.PlantParams(), hs.FOFA(), "sine2"),
    (hs.ServoValvePlantParams(), hs.LOFC(), "p2p"),
    (hs.TwoChamberPlantParams(), hs.PIDFF(), "sine1"),
], ids=["fofa-ideal", "lofc-servo", "pidff-two-chamber"])
@pytest.mark.parametrize("segment", [2**18, 100_003])
def test_a_streamed_call_gives_the_whole_call_bit_for_bit(plant, ctrl, ref, segment, monkeypatch):
    whole = _batch(plant, ctrl, ref)
    calls = []
    streamed_fn = engine.execute_streamed
    monkeypatch.setattr(engine, "STREAM_SAMPLES", segment)
    monkeypatch.setattr(engine, "execute_streamed", lambda *a, **k: calls.append(1) or streamed_fn(*a, **k))
    streamed = _batch(plant, ctrl, ref)
    assert calls, "the call was not streamed"
    np.testing.assert_array_equal(np.asarray(streamed.summaries), np.asarray(whole.summaries))
    assert list(streamed.status) == list(whole.status)
    np.testing.assert_array_equal(streamed.t_stop, whole.t_stop)


def test_noisy_or_logged_calls_are_not_streamed(monkeypatch):
    monkeypatch.setattr(engine, "STREAM_SAMPLES", 2**18)
    monkeypatch.setattr(engine, "execute_streamed", lambda *a, **k: pytest.fail("streamed"))
    _batch(hs.PlantParams(), hs.PID(), "sine2", noise_std=1e-6)
    hs.simulate(hs.PlantParams(), hs.PID(), "sine2", DURATION, dt=DT)


@pytest.mark.parametrize("tracking_bound", [None, 0.05])
def test_a_streamed_run_that_loses_tracking_stops_where_the_whole_run_stops(tracking_bound, monkeypatch):
    """The streamed call evaluates the reference once: a run with a default bound goes through the
    segments with the largest bound the default can be and is run again with its own where its
    error passed it. The statuses and stop times are those of the whole call all the same."""
    kt = hs.PlantParams().kt
    plants = [hs.PlantParams(), hs.PlantParams(m=400.0), hs.PlantParams(kt=0.05 * kt), hs.PlantParams(kt=0.01 * kt)]
    ctrl = hs.PID()  # on sine2: the two weak valves fall behind and lose tracking, the others complete

    def batch():
        return hs.simulate_batch(plants, ctrl, "sine2", DURATION, dt=DT, tracking_bound=tracking_bound)

    whole = batch()
    assert "lost_tracking" in list(whole.status)
    calls = []
    streamed_fn = engine.execute_streamed
    monkeypatch.setattr(engine, "STREAM_SAMPLES", 100_003)
    monkeypatch.setattr(engine, "execute_streamed", lambda *a, **k: calls.append(1) or streamed_fn(*a, **k))
    streamed = batch()
    assert calls, "the call was not streamed"
    np.testing.assert_array_equal(np.asarray(streamed.summaries), np.asarray(whole.summaries))
    assert list(streamed.status) == list(whole.status)
    np.testing.assert_array_equal(streamed.t_stop, whole.t_stop)


def test_a_streamed_call_tells_its_progress_segment_by_segment(monkeypatch):
    """The progress bar of a long metrics-only call moves with each segment (a run's share per
    segment), not only at the end, and reaches the number of runs."""
    from hydroservo.simulation import batch as batch_module

    class Bar:
        def __init__(self):
            self.steps = []

        def update(self, k):
            self.steps.append(k)

        def close(self):
            pass

    bar = Bar()
    monkeypatch.setattr(batch_module, "_progress_bar", lambda total: bar)
    monkeypatch.setattr(engine, "STREAM_SAMPLES", 100_003)
    hs.simulate_batch(hs.PlantParams(), hs.PID(), "sine2", DURATION, dt=DT, seeds=range(3), progress=True)
    n = round(DURATION / DT) + 1
    assert len(bar.steps) == -(-n // 100_003)  # one step per segment
    assert sum(bar.steps) == pytest.approx(3.0) and all(0 < k < 3 for k in bar.steps)


@pytest.mark.parametrize("segment", [2**18, 100_003])
def test_a_streamed_call_evaluates_each_slice_of_its_input_tables_once(segment, monkeypatch):
    """Consecutive segments share the table slice that holds the grid point after a segment's last
    sample; it is kept (inputs._chunks' memo), not evaluated again for the next segment."""
    from hydroservo.simulation import inputs

    starts = []
    evaluate = inputs.evaluate_signal
    monkeypatch.setattr(inputs, "evaluate_signal", lambda name, f, t: starts.append(float(t[0])) or evaluate(name, f, t))
    monkeypatch.setattr(engine, "STREAM_SAMPLES", segment)
    r = hs.simulate_batch(hs.PlantParams(), hs.PID(), "sine2", DURATION, dt=DT, keep="metrics")
    assert r.ok.all()
    n_grid = 2 * int(round(DURATION / DT)) * hs.PlantParams().substeps_for(DT) + 1
    assert len(starts) == len(set(starts)) == -(-n_grid // inputs.EVAL_CHUNK)
