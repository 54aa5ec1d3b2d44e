import pytest

import dfc


def test_check_a_clean_architecture_gives_no_errors(catching):
    diags = dfc.check(catching)
    assert [d for d in diags if d.severity == "error"] == []


def test_check_gives_the_diagnostics_of_dfc_check(repo, cli):
    bad = repo / "tests" / "bad" / "unknown_element.toml"
    if not bad.exists():
        bad = sorted((repo / "tests" / "bad").glob("*.toml"))[0]
    diags = dfc.check(bad)
    assert diags, f"{bad} should not check"
    json_out = cli("check", "--format", "json", bad, check=False)
    import json

    doc = json.loads(json_out.stdout)
    assert [(d.code, d.message, d.line, d.column) for d in diags] == [
        (x["code"], x["message"], x.get("line"), x.get("column")) for x in doc["diagnostics"]
    ]
    first = diags[0]
    assert first.code.startswith("dfc::")
    assert first.file and first.file.endswith(".toml")
    assert first.line >= 1 and first.column >= 1
    assert first.code in repr(first)


def test_check_against_a_world(reach):
    # The point-mass architecture's ports are not the catching world's.
    diags = dfc.check(reach, world="catching")
    codes = {d.code for d in diags if d.severity == "error"}
    assert "dfc::missing-port" in codes, diags
    assert dfc.check(reach, world="null") == []
    with pytest.raises(dfc.SetupError, match="unknown world"):
        dfc.check(reach, world="nowhere")


def test_compile_gives_a_plan_with_its_tunables(catching):
    plan = dfc.compile(catching)
    assert plan.name == "catching"
    assert plan.dt > 0
    assert "ball.catch_point" in plan.sensors
    assert "arm.x_cmd" in plan.motors
    assert any(k.startswith("node.") and k.endswith(".h") for k in plan.params)
    assert "mtc.int" in plan.channels
    assert "catching" in repr(plan)


def test_compile_with_set_changes_the_value_and_checks_it(reach):
    plan = dfc.compile(reach)
    key = "field.target.kernel.c_exc"
    assert plan.params[key] == 5.0
    tuned = dfc.compile(reach, set={key: 6.5})
    assert tuned.params[key] == 6.5
    # A value that breaks a rule of the file: a negative time constant.
    with pytest.raises(dfc.CheckError) as e:
        dfc.compile(reach, set={"node.arrived.tau": -1.0})
    assert any(d.code == "dfc::bad-tau" for d in e.value.diagnostics), e.value.diagnostics


def test_compile_refuses_an_unknown_tunable_with_a_suggestion(reach):
    with pytest.raises(dfc.CheckError) as e:
        dfc.compile(reach, set={"field.target.kernel.c_exe": 6.0})
    (d,) = e.value.diagnostics
    assert d.code == "dfc::unknown-element"
    assert "field.target.kernel.c_exc" in d.hint
    assert "c_exe" in str(e.value)


def test_compile_errors_carry_the_diagnostics(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[architecture]\nname = "b"\ndt = 0.01\n\n[node.a]\ninputs = [{ boost = "nothing", weight = 1.0 }]\n')
    with pytest.raises(dfc.CheckError) as e:
        dfc.compile(bad)
    assert isinstance(e.value, dfc.DfcError)
    d = e.value.diagnostics[0]
    assert d.code == "dfc::unknown-element"
    assert d.file.endswith("bad.toml") and d.line == 6
    with pytest.raises(dfc.CheckError) as e:
        dfc.compile(tmp_path / "missing.toml")
    assert e.value.diagnostics[0].code == "dfc::io"
