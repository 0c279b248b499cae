"""The cache of user model files (``halfcar_sym.core.cache``), ``--model PATH`` and ``halfcar generate``.

The model file used is the package's oscillator definition copied under
another name, so its numbers have a closed form: ``det A = s^2 + 2 zeta wn s
+ wn^2 + g e^{-s tau}``, at ``tau = 0`` the roots ``-zeta wn +- i sqrt(wn^2 + g
- zeta^2 wn^2)``.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import halfcar_sym
from halfcar_sym import codegen, runtime
from halfcar_sym.core import cache
from halfcar_sym.core.errors import ModelError, OutputError, SizeLimitError
from halfcar_sym.core.loader import check_module, load_model
from tests.cli_helpers import run_main

OSCILLATOR = Path(halfcar_sym.__file__).parent / "definitions" / "oscillator.py"


def model_file(folder: Path, name: str = "myosc", wn: str = "1.0", file_name: str | None = None) -> Path:
    """The oscillator definition as a user's file with model name ``name`` and default ``wn``."""
    text = OSCILLATOR.read_text(encoding="utf-8")
    text = text.replace('name="oscillator"', f'name="{name}"')
    text = text.replace('parameter("wn", "rad/s", 1.0,', f'parameter("wn", "rad/s", {wn},')
    path = folder / (file_name or f"{name}.py")
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def cache_folder(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv(cache.CACHE_ENV, str(folder))
    return folder


# ------------------------------------------------------------------------------------------------
# Where the cache is, and the key


def test_cache_folder_rule():
    """The XDG Base Directory Specification 0.8: ``$XDG_CACHE_HOME`` if set to an absolute path, else ``~/.cache``."""
    home = {"HOME": "/home/u"}
    assert cache.cache_dir(home, "linux") == Path("/home/u/.cache/halfcar-sym")
    assert cache.cache_dir({**home, "XDG_CACHE_HOME": "/var/c"}, "linux") == Path("/var/c/halfcar-sym")
    assert cache.cache_dir({**home, "XDG_CACHE_HOME": "rel/c"}, "linux") == Path("/home/u/.cache/halfcar-sym")
    assert cache.cache_dir({**home, "HALFCAR_CACHE": "/x/y", "XDG_CACHE_HOME": "/var/c"}, "linux") == Path("/x/y")
    assert cache.cache_dir({**home, "HALFCAR_CACHE": ""}, "linux") == Path("/home/u/.cache/halfcar-sym")
    assert cache.cache_dir(home, "darwin") == Path("/home/u/Library/Caches/halfcar-sym")
    relative = cache.cache_dir({**home, "HALFCAR_CACHE": "here"}, "linux")
    assert relative == Path(os.getcwd()) / "here"


def test_model_path_rule():
    for text in ("./m.toml", "m.toml", "m.py", "a/b", "../halfcar", "/abs/model"):
        assert cache.is_model_path(text), text
    for text in ("halfcar", "halfcar-paper", "oscillator", "m.txt", ""):
        assert not cache.is_model_path(text), text


def test_key_is_sha256_of_content_and_versions(tmp_path):
    """The key as documented, recomputed here with hashlib; an edit of one byte changes it, nothing else does."""
    path = model_file(tmp_path)
    data = path.read_bytes()
    version = codegen.GENERATOR_VERSION
    expected = hashlib.sha256(data + f"\0generator {version}\0runtime {runtime.VERSION}".encode()).hexdigest()[:16]
    assert cache.cache_key(data) == expected
    copy = tmp_path / "elsewhere" / "other_name.py"
    copy.parent.mkdir()
    copy.write_bytes(data)
    assert cache.cache_key(copy.read_bytes()) == expected  # same content, other path: same key
    edited = data.replace(b"1.0,", b"1.5,", 1)
    assert edited != data and cache.cache_key(edited) != expected


def test_key_changes_with_the_runtime_version(tmp_path, monkeypatch):
    data = model_file(tmp_path).read_bytes()
    before = cache.cache_key(data)
    monkeypatch.setattr(runtime, "VERSION", runtime.VERSION + 1)
    assert cache.cache_key(data) != before


# ------------------------------------------------------------------------------------------------
# Loading in one process


def test_first_load_derives_and_says_so_once(tmp_path, cache_folder, capsys):
    path = model_file(tmp_path)
    model = load_model(str(path))
    err = capsys.readouterr().err
    key = cache.cache_key(path.read_bytes())
    assert err == f"halfcar: generating model myosc from {path} into {cache_folder} (first use of this file)\n"
    assert model.name == "myosc" and (cache_folder / f"myosc-{key}.py").is_file()
    p = model.parameters(zeta=0.05, wn=2.0)
    P, Q = model.kernels.char_coeffs(p)
    np.testing.assert_allclose(P, [1.0, 2 * 0.05 * 2.0, 4.0], rtol=1e-15)  # s^2 + 2 zeta wn s + wn^2
    np.testing.assert_allclose(Q, [1.0], rtol=1e-15)
    again = cache.load_file(path, check_module)
    assert not again.generated and again.module is model.kernels
    assert capsys.readouterr().err == ""


def test_edited_file_is_derived_by_itself(tmp_path, cache_folder, capsys):
    path = model_file(tmp_path, name="edited")
    first = cache.load_file(path, check_module)
    path.write_text(path.read_text().replace('parameter("wn", "rad/s", 1.0,', 'parameter("wn", "rad/s", 3.0,'))
    second = cache.load_file(path, check_module)
    assert first.generated and second.generated and first.entry != second.entry
    assert first.module.PARAM_DEFAULTS == (0.05, 1.0) and second.module.PARAM_DEFAULTS == (0.05, 3.0)
    assert capsys.readouterr().err.count("first use of this file") == 2
    assert sorted(p.name for p in cache_folder.glob("edited-*.py")) == sorted([first.entry.name, second.entry.name])


def test_prune_keeps_the_newest_of_one_name(tmp_path):
    """Six generations of ``m`` (mtimes 1..6 s) and one of ``m-x``: the four newest of ``m`` stay, ``m-x`` too."""
    folder = tmp_path
    (folder / "__pycache__").mkdir()
    keys = [f"{k:016x}" for k in range(6)]
    for k, key in enumerate(keys):
        entry = folder / f"m-{key}.py"
        entry.write_text("x = 1\n")
        (folder / "__pycache__" / f"m-{key}.char_det_ds-82.py311.nbi").write_text("")
        os.utime(entry, ns=(10**9 * (k + 1), 10**9 * (k + 1)))
    other = folder / f"m-x-{keys[0]}.py"
    other.write_text("x = 1\n")
    removed = cache.prune(folder, "m", keep=4)
    assert sorted(p.name for p in removed) == [f"m-{keys[0]}.py", f"m-{keys[1]}.py"]
    assert sorted(p.name for p in folder.glob("*.py")) == sorted([other.name] + [f"m-{k}.py" for k in keys[2:]])
    assert sorted(p.name.split(".")[0] for p in (folder / "__pycache__").iterdir()) == [f"m-{k}" for k in keys[2:]]


def test_damaged_entry_is_derived_again(tmp_path, cache_folder, capsys):
    path = model_file(tmp_path, name="damaged")
    key = cache.cache_key(path.read_bytes())
    cache_folder.mkdir()
    (cache_folder / f"damaged-{key}.py").write_text("MODEL_NAME = 'damaged'\n")  # not a kernel module
    loaded = cache.load_file(path, check_module)
    assert loaded.generated and loaded.module.char_coeffs(np.array([0.05, 1.0]))[0].tolist() == [1.0, 0.1, 1.0]
    assert "first use of this file" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------
# Refusals: one line, exit 2


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda d: d / "missing.toml", "no such file"),
        (lambda d: d / "sub" / "missing", "no such file"),
        (lambda d: (d / "adir.py").mkdir() or d / "adir.py", "is not a file"),
        (lambda d: (d / "m.txt").write_text("x") and d / "m.txt", "ends .toml or .py"),
        (lambda d: (d / "bad.py").write_text("def build(:\n") and d / "bad.py", "cannot import the definition"),
        (lambda d: (d / "nobuild.py").write_text("x = 1\n") and d / "nobuild.py", "no build()"),
        (lambda d: model_file(d, name="oscillator", file_name="clash.py"), "is a shipped model's"),
    ],
    ids=["missing", "missing-dir", "directory", "suffix", "syntax", "no-build", "shipped-name"],
)
def test_bad_model_file_is_one_line_exit_2_and_writes_nothing(tmp_path, cache_folder, make, needle):
    path = make(tmp_path)
    code, out, err = run_main(["roots", "--model", str(path), "--gain", "0", "--delay", "0"])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err, err
    assert not list(cache_folder.glob("*.py")) if cache_folder.exists() else True


def test_file_over_one_megabyte_is_refused_before_reading(tmp_path, cache_folder):
    path = tmp_path / "big.toml"
    path.write_bytes(b"#" * (cache.MAX_MODEL_FILE_BYTES + 1))
    with pytest.raises(SizeLimitError, match="1000001 bytes; the limit is 1000000"):
        cache.read_model_file(path)
    code, _, err = run_main(["generate", str(path)])
    assert code == 2 and err.count("\n") == 1 and "limit" in err
    path.write_bytes(b"#" * cache.MAX_MODEL_FILE_BYTES)  # exactly the limit is read
    assert len(cache.read_model_file(path)) == cache.MAX_MODEL_FILE_BYTES


def test_unwritable_cache_is_one_line_naming_the_variable(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder\n")
    monkeypatch.setenv(cache.CACHE_ENV, str(blocker / "cache"))
    path = model_file(tmp_path, name="nowhere")
    with pytest.raises(OutputError, match="set HALFCAR_CACHE to a writable folder"):
        cache.load_file(path, check_module)
    code, out, err = run_main(["roots", "--model", str(path), "--gain", "0", "--delay", "0", "--json"])
    assert code == 2 and out == "" and err.count("\n") == 1 and "HALFCAR_CACHE" in err, err


def test_load_model_names_paths_in_its_error():
    with pytest.raises(ModelError, match=r"unknown model 'truck' .*or a path to a \.toml or \.py model file"):
        load_model("truck")


# ------------------------------------------------------------------------------------------------
# Across processes: the second command neither derives nor compiles


SECOND_RUN = """
import contextlib, io, json, sys
from halfcar_sym.cli import main
from halfcar_sym.core.loader import load_model
out = io.StringIO()
with contextlib.redirect_stdout(out):
    rc = main(["roots", "--model", sys.argv[1], "--gain", "0.5", "--delay", "0", "--json"])
model = load_model(sys.argv[1])
kernel = model.kernels.char_det_ds  # roots ran interpreted: call the compiled kernel itself
kernel(0.1 + 1j, 0.5, 0.0, model.parameters())
print(json.dumps({
    "rc": rc,
    "roots": json.loads(out.getvalue())["roots"],
    "sympy": sorted(m for m in sys.modules if m.split(".")[0] == "sympy"),
    "hits": sum(kernel.stats.cache_hits.values()),
    "misses": sum(kernel.stats.cache_misses.values()),
}))
"""


def _second_run(path: Path, env: dict) -> tuple[dict, str]:
    res = subprocess.run([sys.executable, "-c", SECOND_RUN, str(path)], capture_output=True, text=True, env=env,
                         cwd=path.parent)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout), res.stderr


def test_second_process_imports_no_sympy_and_hits_numba_cache(tmp_path):
    """First process derives (stderr line) and compiles; the second imports no SymPy and loads the compiled kernel.

    Roots at tau = 0 against the closed form -zeta wn +- i sqrt(wn^2 + g - zeta^2 wn^2), zeta 0.05, wn 1, g 0.5.
    """
    env = dict(os.environ, HALFCAR_CACHE=str(tmp_path / "cache"))
    path = model_file(tmp_path, name="procs")
    first, err = _second_run(path, env)
    assert err.count("\n") == 1 and "generating model procs" in err
    assert first["misses"] >= 1 and first["hits"] == 0  # compiled here, into numba's cache
    second, err = _second_run(path, env)
    assert err == ""  # found in the cache: nothing said
    assert second["rc"] == 0 and second["sympy"] == []
    assert second["hits"] >= 1 and second["misses"] == 0
    expected = [-0.05 + 1j * np.sqrt(1.5 - 0.0025), -0.05 - 1j * np.sqrt(1.5 - 0.0025)]
    got = sorted((complex(r["re"], r["im"]) for r in second["roots"]), key=lambda z: -z.imag)
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_generate_command(tmp_path, cache_folder):
    path = model_file(tmp_path, name="gen")
    code, out, err = run_main(["generate", str(path), "--json"])
    assert code == 0, err
    data = json.loads(out)
    key = cache.cache_key(path.read_bytes())
    assert data["model"] == "gen" and data["generated"] is True
    assert data["module"] == str(cache_folder / f"gen-{key}.py") and data["source"] == str(path)
    assert [c["name"] for c in data["controls"]] == ["g", "tau"]
    assert [c["kind"] for c in data["controls"]] == ["gain", "delay"]
    assert "first use of this file" in err
    start = time.perf_counter()
    code, out, err = run_main(["generate", str(path)])
    assert code == 0 and err == "" and time.perf_counter() - start < 1.0
    assert "found in the cache" in out and str(cache_folder / f"gen-{key}.py") in out
    code, out, err = run_main(["generate", "oscillator"])
    assert code == 2 and out == "" and "is a shipped model" in err and err.count("\n") == 1


TOML_SECOND_RUN = """
import contextlib, io, json, sys
import numpy as np
from halfcar_sym.cli import main
from halfcar_sym.core.loader import load_model
out = io.StringIO()
with contextlib.redirect_stdout(out):
    rc = main(["generate", sys.argv[1], "--json"])
model = load_model(sys.argv[1])
p = model.parameters()
X = model.kernels.delta_matrices(p, model.controls({"kp": 1500.0, "kv": 200.0, "tau": 0.01}))
print(json.dumps({
    "rc": rc,
    "generate": json.loads(out.getvalue()),
    "C1": X[1, 1].tolist(),
    "K1": X[0, 1].tolist(),
    "sympy": sorted(m for m in sys.modules if m.split(".")[0] == "sympy"),
}))
"""


def test_toml_model_second_process_imports_no_sympy(tmp_path):
    """The issue's PD quarter car: derived once, then loaded and evaluated without SymPy.

    From the file by hand: K_1 = kp [[1, 0], [-1, 0]] and C_1 = kv [[1, 0], [-1, 0]] (force along x_s - x_u
    from x_s(t - tau) and x_s'(t - tau)).
    """
    env = dict(os.environ, HALFCAR_CACHE=str(tmp_path / "cache"))
    path = tmp_path / "qc.toml"
    path.write_bytes((Path(halfcar_sym.__file__).parents[1] / "examples" / "quarter_car_pd.toml").read_bytes())
    first = subprocess.run([sys.executable, "-m", "halfcar_sym.cli", "generate", str(path)], capture_output=True,
                           text=True, env=env, cwd=tmp_path)
    assert first.returncode == 0 and "first use of this file" in first.stderr, first.stderr
    res = subprocess.run([sys.executable, "-c", TOML_SECOND_RUN, str(path)], capture_output=True, text=True,
                         env=env, cwd=tmp_path)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    data = json.loads(res.stdout)
    assert data["rc"] == 0 and data["sympy"] == [] and data["generate"]["generated"] is False
    assert data["generate"]["single_loop"] is False
    assert data["K1"] == [[1500.0, 0.0], [-1500.0, 0.0]] and data["C1"] == [[200.0, 0.0], [-200.0, 0.0]]
