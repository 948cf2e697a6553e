"""The core install works without the optional extras; a command that needs one says which."""

from __future__ import annotations

import subprocess
import sys
import textwrap

#: Run the CLI with the extras' modules made unimportable, as in a core install.
_BLOCKED = textwrap.dedent("""
    import importlib.abc, sys
    BLOCKED = {"torch", "onnx", "fastapi", "uvicorn", "starlette", "pydantic", "ray"}
    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None
    sys.meta_path.insert(0, Block())
    from autocomplete3d.cli import main
    raise SystemExit(main(sys.argv[1:]))
""")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _BLOCKED, *args], capture_output=True,
                          text=True, timeout=300)


def test_the_demo_runs_without_torch_fastapi_or_ray(tmp_path):
    r = _run("demo", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "Metrics" in r.stdout
    assert (tmp_path / "flight.png").stat().st_size > 0
    assert (tmp_path / "flight.jsonl").stat().st_size > 0


def test_predict_runs_without_torch(tmp_path):
    t = [0.05 * i for i in range(400)]
    rows = "\n".join(f"{ti},{-0.9 * __import__('math').sin(0.3 * ti)},"
                     f"{0.9 * __import__('math').cos(0.3 * ti)},0.0" for ti in t)
    (tmp_path / "circle.csv").write_text("t,vx,vy,vz\n" + rows + "\n")
    r = _run("predict", "--json", str(tmp_path / "circle.csv"))
    assert r.returncode in (0, 1), r.stderr
    assert '"file"' in r.stdout and "Traceback" not in r.stderr


def test_a_command_needing_an_extra_names_it():
    r = _run("fly", "--no-browser", "--port", "1")
    assert r.returncode == 2
    assert "pip install -e '.[ui]'" in r.stderr
    assert "Traceback" not in r.stderr
    r = _run("train", "--data", "nowhere", "--out", "nowhere")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
