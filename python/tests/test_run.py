import csv
import io
import json
import math

import numpy as np
import pytest

import dfc


@pytest.fixture(scope="module")
def catch(catching):
    plan = dfc.compile(catching)
    return plan, plan.run(world="catching", scenario="success", seed=1)


def test_the_catch_records_every_channel_per_step(catch):
    plan, run = catch
    n = run.steps
    assert n == len(run) == run.t.shape[0] > 100
    assert np.allclose(np.diff(run.t), plan.dt)
    assert run.channels["mtc.int"].shape == (n,)
    fields = [c for c, u in run.units.items() if run.channels[c].ndim == 2]
    assert fields, "the catching architecture has fields"
    f = fields[0]
    assert run.channels[f].shape == (n, run.positions(f).shape[0])
    assert any(name.startswith("world.") for name in run.channels)
    assert run.metadata["world"] == "catching"
    assert run.metadata["seed"] == 1
    assert run.metadata["scenario"] == "success"


def test_the_catch_is_caught_at_0_675_s(catch):
    _, run = catch
    world = [e for e in run.events if e["source"] == "world"]
    names = [e["event"] for e in world]
    assert names[:3] == ["launched", "detected", "caught"], names
    caught = next(e for e in world if e["event"] == "caught")
    assert abs(caught["t"] - 0.675) < 0.01
    on = [e for e in run.events if e["source"] == "mtc.int" and e["event"] == "on"]
    assert on and abs(on[0]["t"] - 0.34) < 0.03


def _events(text):
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def test_the_catch_from_python_gives_the_events_of_the_command_line(catch, cli, catching, tmp_path):
    _, run = catch
    out = tmp_path / "success.mcap"
    cli("run", catching, "--world", "catching", "--scenario", "success", "--seed", "1", "--out", out)
    theirs = _events(cli("events", "--json", out).stdout)
    ours = run.events
    assert [(e["source"], e["event"]) for e in ours] == [(e["source"], e["event"]) for e in theirs]
    # The command line's trace holds f32 values: an on/off crossing may fall a
    # step apart; the world's events are the same to the microsecond.
    dt = catch[0].dt
    for a, b in zip(ours, theirs):
        assert abs(a["t"] - b["t"]) <= dt * 1.01, (a, b)
        if a["source"] == "world":
            assert abs(a["t"] - b["t"]) < 1e-6 and a["detail"] == b.get("detail", "")


def test_read_trace_gives_the_numbers_of_dfc_export(cli, catching, tmp_path):
    out = tmp_path / "r.mcap"
    cli("run", catching, "--world", "catching", "--scenario", "success", "--seed", "2",
        "--duration", "0.5", "--out", out)
    run = dfc.read_trace(out)
    assert run.steps is None
    rows = list(csv.reader(io.StringIO(cli("export", out).stdout)))
    header, body = rows[0], rows[1:]
    assert header[0] == "t"
    assert len(body) == len(run.t) == round(0.5 / dfc.compile(catching).dt)
    t = np.array([float(r[0]) for r in body])
    # `dfc export` prints t with 4 decimals and values with 6.
    assert np.allclose(t, run.t, rtol=0, atol=5.01e-5)
    for j, name in enumerate(header[1:], start=1):
        col = np.array([float(r[j]) if r[j] not in ("", "NaN", "nan") else math.nan for r in body])
        ours = run.channels[name]
        assert ours.shape == col.shape, name
        assert np.allclose(ours, col, rtol=0, atol=5.01e-7, equal_nan=True), name


def test_save_writes_a_trace_the_command_line_reads(catch, cli, tmp_path):
    _, run = catch
    p = tmp_path / "saved.mcap"
    run.save(p)
    back = dfc.read_trace(p)
    assert set(back.channels) == set(run.channels)
    for name, a in run.channels.items():
        assert np.allclose(back.channels[name], a.astype(np.float32), rtol=1e-6, equal_nan=True), name
    theirs = _events(cli("events", "--json", p).stdout)
    assert [(e["source"], e["event"]) for e in theirs] == [
        (e["source"], e["event"]) for e in back.events
    ]
    j = tmp_path / "saved_json.mcap"
    run.save(j, encoding="json")
    exact = dfc.read_trace(j)
    assert np.array_equal(exact.channels["mtc.int"], run.channels["mtc.int"])
    with pytest.raises(ValueError, match="encoding"):
        run.save(tmp_path / "x.mcap", encoding="csv")


def test_record_chooses_the_channels(catching):
    plan = dfc.compile(catching)
    run = plan.run(world="catching", scenario="success", seed=1, duration=0.2, record=["mtc.*"])
    assert run.channels and all(k.startswith("mtc.") for k in run.channels)
    assert run.t.shape == (20,) or run.t.shape[0] == round(0.2 / plan.dt)
    nothing = plan.run(world="catching", scenario="success", seed=1, duration=0.2, record=[])
    assert nothing.channels == {}
    sparse = plan.run(world="catching", seed=1, duration=0.2, every=4)
    assert len(sparse.t) == math.ceil(round(0.2 / plan.dt) / 4)


def test_same_seed_same_numbers(catching):
    plan = dfc.compile(catching)
    a = plan.run(world="catching", scenario="success", seed=3, duration=0.3)
    b = plan.run(world="catching", scenario="success", seed=3, duration=0.3)
    c = plan.run(world="catching", scenario="success", seed=4, duration=0.3)
    assert np.array_equal(a.channels["mtc.int"], b.channels["mtc.int"])
    assert not all(np.array_equal(a.channels[k], c.channels[k]) for k in a.channels)


def test_bad_run_arguments_are_clear_errors(catching):
    plan = dfc.compile(catching)
    with pytest.raises(dfc.SetupError, match="unknown world `nowhere`"):
        plan.run(world="nowhere")
    with pytest.raises(dfc.SetupError, match="duration"):
        plan.run(world="catching", duration=-1.0)
    with pytest.raises(dfc.SetupError, match="scenario"):
        plan.run(world="catching", scenario="no-such-scenario")
    with pytest.raises(dfc.SetupError, match="does not fit world"):
        plan.run(world="plane", duration=0.1)
    with pytest.raises(dfc.TraceError):
        dfc.read_trace(catching)


def test_a_run_that_stops_raises_with_what_it_recorded(tmp_path, reach):
    plan = dfc.compile(reach)
    scenario = tmp_path / "nan.toml"
    scenario.write_text('["target.x"]\npoints = [[0.0, 0.3], [0.2, 0.3], [0.2001, nan]]\n["mass.x"]\npoints = [[0.0, 0.0]]\n')
    with pytest.raises(dfc.RunError) as e:
        plan.run(world="null", scenario=str(scenario), duration=1.0)
    err = e.value
    assert err.kind == "stale-sensor" and err.element == "target.x"
    assert 20 <= err.step <= 27, err.step
    assert len(err.run.t) == err.step
