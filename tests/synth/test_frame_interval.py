"""``--frame-interval``: frames further apart sample the same traffic sparser, over several signal cycles."""
from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.synth import TrafficConfig, make_scene
from sgv3d_data.synth.traffic import _GREEN_S, SIGNAL_CYCLE_S

W, H = 160, 90


def _scene(frames: int, interval: float, index: int = 1, **traffic):
    return make_scene(index, domain="source", seed=0, width=W, height=H, frames=frames,
                      traffic=TrafficConfig(frame_interval_s=interval, **traffic))


def _key(states):
    return [(s.track_id, round(s.x, 9), round(s.y, 9), s.yaw, s.phase) for s in states]


@pytest.mark.parametrize("index", [0, 1])  # a straight road and an intersection
def test_a_longer_interval_samples_the_same_traffic_sparser(index):
    dense, sparse = _scene(24, 1.0, index), _scene(8, 3.0, index)
    assert sparse.traffic.signal_offset == dense.traffic.signal_offset
    for t in range(8):
        assert _key(sparse.traffic.states(t)) == _key(dense.traffic.states(3 * t)), t


def test_frames_30_s_apart_span_several_signal_cycles():
    scene = _scene(12, 30.0)
    assert scene.layout.kind == "intersection"
    phases = [scene.traffic.signal_phase(t) for t in range(12)]
    assert 11 * 30.0 / SIGNAL_CYCLE_S > 7  # 330 s of traffic
    main_green = [_GREEN_S[0][0] <= p < _GREEN_S[0][1] for p in phases]
    minor_green = [_GREEN_S[1][0] <= p < _GREEN_S[1][1] for p in phases]
    assert any(main_green) and any(minor_green) and not all(main_green)  # frames at both greens and at red
    dense = _scene(12, 1.0)  # 11 s: less than one cycle, one phase or two
    dense_green = {_GREEN_S[0][0] <= dense.traffic.signal_phase(t) < _GREEN_S[0][1] for t in range(12)}
    assert len(dense_green) <= 2
    # most road users of a frame are gone 30 s later; at 1 s apart nearly all remain
    tracks = [{s.track_id for s in sc.traffic.states(t)} for sc in (scene, dense) for t in (0, 1)]
    assert len(tracks[0] & tracks[1]) < 0.5 * len(tracks[0]) and len(tracks[2] & tracks[3]) > 0.8 * len(tracks[2])


def test_long_intervals_are_deterministic_and_keep_a_parked_vehicle_still():
    a, b = _scene(6, 20.0, stopped_vehicle_fraction=0.5), _scene(6, 20.0, stopped_vehicle_fraction=0.5)
    assert all(_key(a.traffic.states(t)) == _key(b.traffic.states(t)) for t in range(6))
    track = a.traffic.parked
    places = [next(((s.x, s.y) for s in a.traffic.states(t) if s.track_id == track), None) for t in range(6)]
    assert places[0] == places[1] == places[2] and places[3] != places[2]
    assert TrafficConfig(frame_interval_s=20.0).step_s == 1.0 and TrafficConfig(frame_interval_s=2.5).substeps == 3


def test_cli_records_the_interval_and_the_step(tmp_path):
    out = tmp_path / "world"
    r = CliRunner().invoke(ssdg, ["synth", str(out), "--scenes", "1", "--heldout-scenes", "0", "--frames", "3",
                                  "--size", "96x64", "--frame-interval", "45", "--quiet"])
    assert r.exit_code == 0, r.output
    scene = json.loads((out / "truth" / "scenes.json").read_text())["scenes"]["scene0"]
    assert scene["frame_interval_s"] == 45.0 and scene["simulation_step_s"] == 1.0


def test_traffic_docstring_examples_run():
    import doctest

    from sgv3d_data.synth import traffic

    result = doctest.testmod(traffic)
    assert result.attempted > 0 and result.failed == 0
