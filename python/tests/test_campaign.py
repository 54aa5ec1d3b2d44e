import json

import pytest

import dfc


def test_campaign_gives_the_rows_and_summary_of_dfc_campaign(cli, tmp_path):
    rows, summary = dfc.campaign(None, sequences=3, seed=5, max_seconds=4.0, jobs=2, as_frame=False)
    assert [r["index"] for r in rows] == [0, 1, 2]
    assert summary["sequences"] == 3
    assert summary["hits"] == sum(r["hits"] for r in rows)
    out = tmp_path / "c.jsonl"
    cli("campaign", "--scripted", "--sequences", "3", "--seed", "5", "--max-seconds", "4",
        "--jobs", "1", "--out", out)
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    theirs = [x for x in lines if "index" in x]
    assert rows == theirs
    assert summary == next(x["summary"] for x in lines if "summary" in x)


def test_campaign_rows_as_a_dataframe():
    pd = pytest.importorskip("pandas")
    rows, summary = dfc.campaign(None, sequences=2, seed=1, max_seconds=2.0, as_frame=True)
    assert isinstance(rows, pd.DataFrame)
    assert list(rows["index"]) == [0, 1]
    assert {"hits", "end", "t_end", "hit_list"} <= set(rows.columns)


def test_campaign_arguments_are_checked(catching):
    with pytest.raises(dfc.SetupError, match="sequences"):
        dfc.campaign(None, sequences=0)
    with pytest.raises(dfc.SetupError, match="max_seconds"):
        dfc.campaign(None, sequences=1, max_seconds=-1.0)
    # The catching architecture has none of the plane world's ports.
    with pytest.raises(dfc.SetupError):
        dfc.campaign(catching, sequences=1, max_seconds=1.0)
