"""The package as shipped: the stubs name what the module has, the notebook
carries no outputs, the examples' architecture checks."""

import ast
import json
import pathlib

import dfc
from dfc import _dfc

PKG = pathlib.Path(__file__).resolve().parents[1]


def test_the_stubs_name_exactly_what_the_module_has():
    tree = ast.parse((PKG / "dfc" / "_dfc.pyi").read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    stubbed.discard("World")  # a Protocol for type checkers, not a class of the module
    public = {n for n in dir(_dfc) if not n.startswith("_")}
    assert stubbed == public
    for cls in ("Plan", "Run", "Simulation", "Diagnostic"):
        node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls)
        methods = {f.name for f in node.body if isinstance(f, ast.FunctionDef)}
        have = {m for m in dir(getattr(_dfc, cls)) if not m.startswith("_")}
        assert methods - {"__init__", "__len__"} == have, cls


def test_the_notebook_has_no_outputs_and_names_real_parameters(catching):
    nb = json.loads((PKG / "examples" / "catch.ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and all(c["outputs"] == [] and c["execution_count"] is None for c in code)
    params = dfc.compile(catching).params
    text = "".join("".join(c["source"]) for c in code)
    for name in ("node.mtc.int.h",):
        assert name in text and name in params


def test_the_errors_form_one_hierarchy():
    for e in (dfc.CheckError, dfc.SetupError, dfc.RunError, dfc.TraceError, dfc.InternalError):
        assert issubclass(e, dfc.DfcError)
    assert issubclass(dfc.WorldError, dfc.RunError)
    assert dfc.__version__ == _dfc.__version__


def test_the_examples_run(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(PKG / "examples" / "gym_world.py")],
                       capture_output=True, text=True, check=True)
    assert "mass at 0.400 m" in r.stdout and "after the jump: mass at -0.200 m" in r.stdout
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return  # catch.py draws with matplotlib, which the test environment does not pin
    out = tmp_path / "catch.png"
    subprocess.run([sys.executable, str(PKG / "examples" / "catch.py"), str(out)], check=True)
    assert out.stat().st_size > 10_000
