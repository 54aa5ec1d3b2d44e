import pytest

import dfc


def test_events_as_a_dataframe(reach, point_mass):
    pd = pytest.importorskip("pandas")
    run = dfc.compile(reach).run(world=point_mass(), duration=2.0)
    df = run.events_frame()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["t", "source", "event", "at", "detail"]
    assert len(df) == len(run.events)
    assert "arrived" in set(df["event"])
