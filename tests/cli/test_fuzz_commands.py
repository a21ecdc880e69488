"""A bounded property-based fuzz of every command of the command line, and fault injection.

The commands and their options are enumerated from the Typer application itself, so a new command
or option is fuzzed without a change here. Each case runs the real entry point
(:func:`evenergy.cli.app.main`) in process, with hostile values for one to three options of the command
(NaN, infinities, +-1e300, huge and empty strings, binary files, folders, missing files, dangling
symbolic links, outputs under a file or in place of a folder) on top of a valid baseline, and asserts:

- a failure exits non-zero with exactly one line on standard error, starting ``error:`` (no traceback,
  no warning before it, no internal error), and leaves every file of the work folder as it was;
- a success exits 0 with finite output (no NaN or infinity printed) and writes only where the
  command was told to.

The fault injection at the end: an output that is a folder, a parent that is a file, a read-only
file system and a full disk (a patched writer; a small tmpfs where the test may mount one), SIGTERM
and SIGINT in the middle of a write (subprocesses), and a failure halfway through a multi-file output
(``reproduce``, ``fit map``) that must leave the old output intact.

Bounded: ``EVENERGY_FUZZ_EXAMPLES`` (default 5) examples per command, no deadline; the whole file
runs in well under three minutes on a small machine. The number of cases run is printed in the
terminal summary (tests/conftest.py).
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import io
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import typing
from collections import Counter
from pathlib import Path
from unittest import mock

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.main import get_command

cli_app = importlib.import_module("evenergy.cli.app")
io_mod = importlib.import_module("evenergy._util.io")
REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.fuzz

#: cases run, by command and outcome, and the seconds spent in this file's tests (read by the
#: terminal summary in tests/conftest.py)
CASES: Counter = Counter()
SECONDS = [0.0]


@pytest.fixture(autouse=True)
def _timed():
    t0 = time.monotonic()
    yield
    SECONDS[0] += time.monotonic() - t0


EXAMPLES = int(os.environ.get("EVENERGY_FUZZ_EXAMPLES", "5"))

#: options that start a Dask cluster or contact a scheduler: covered by tests/test_distributed.py,
#: left out here (a fuzzed address must not reach the network, a cluster costs seconds per case)
DISTRIBUTED = {"scheduler", "workers", "resume", "partition_rows", "partition_on"}

#: commands whose successful run takes more than a few seconds: each case gets a hostile vehicle or
#: output, which must be refused before any work
HEAVY = {"reproduce", "fit map", "dataset", "calibrate", "plan"}

OUTPUT_PARAMS = {"out", "plot", "save", "report", "plot_dir"}


# ------------------------------------------------------------------------------------------------
# the commands


def _walk(cmd, path: tuple[str, ...] = ()):
    if hasattr(cmd, "commands"):  # a group (Typer's own click classes: compared by shape, not by type)
        if path and cmd.invoke_without_command:
            yield " ".join(path), cmd
        ctx = cmd.context_class(cmd, info_name=path[-1] if path else "evenergy")
        for name in sorted(cmd.list_commands(ctx)):  # as the group resolves them (the root loads them lazily)
            yield from _walk(cmd.get_command(ctx, name), (*path, name))
    else:
        yield " ".join(path), cmd


COMMANDS: dict = dict(_walk(get_command(cli_app.app)))


def _params(cmd) -> list:
    return [p for p in cmd.params if p.name not in DISTRIBUTED and p.name != "help" and not p.hidden]


def _is_argument(p) -> bool:
    return p.param_type_name == "argument"


def _is_flag(p) -> bool:
    return not _is_argument(p) and bool(getattr(p, "is_flag", False))


def _kind(p) -> str:
    """float, int, path, str or bool: the parameter's annotation with Optional and list taken off."""
    ann = p.type_descriptor.annotation
    while typing.get_origin(ann) is not None:
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        ann = args[0] if args else str
    if ann is bool:
        return "bool"
    if ann in (int, float):
        return ann.__name__
    if isinstance(ann, type) and issubclass(ann, Path):
        return "path"
    return "str"


# ------------------------------------------------------------------------------------------------
# a work folder with good and hostile files


def _make_workspace(d: Path) -> dict[str, Path]:
    f: dict[str, Path] = {}
    t = np.arange(61.0)
    v = np.where((t > 5) & (t < 55), 30.0, 0.0)
    f["trip"] = d / "trip.csv"
    pd.DataFrame({"time_s": t, "speed_kmh": v}).to_csv(f["trip"], index=False)
    f["log"] = d / "log.csv"
    f["log"].write_text("time_s,speed_mps,voltage_v,current_a\n" + "".join(f"{k},10,400,50\n" for k in range(60)))
    f["seg"] = d / "seg.csv"
    f["seg"].write_text("length_m,speed_kmh,grade_pct\n1000,50,0\n2000,90,2\n")
    f["fit"] = d / "fit.csv"
    x = np.linspace(0.0, 1.0, 30)
    pd.DataFrame({"x": x, "y": 2.0 * x + 1.0}).to_csv(f["fit"], index=False)
    f["gpx"] = d / "route.gpx"
    pts = "".join(f'<trkpt lat="{48.0 + 0.001 * k:.4f}" lon="11.0"><ele>500</ele></trkpt>' for k in range(20))
    f["gpx"].write_text(f'<?xml version="1.0"?><gpx version="1.1"><trk><trkseg>{pts}</trkseg></trk></gpx>')
    f["chargers"] = d / "chargers.csv"
    f["chargers"].write_text("name,lat,lon,power_kw\nA,48.01,11.0,50\n")
    # hostile inputs
    f["empty"] = d / "empty.csv"
    f["empty"].write_bytes(b"")
    f["binary"] = d / "binary.csv"
    f["binary"].write_bytes(bytes(range(256)) * 8)
    f["header_only"] = d / "header.csv"
    f["header_only"].write_text("time_s,speed_kmh\n")
    f["dir"] = d / "adir.csv"
    f["dir"].mkdir()
    f["missing"] = d / "missing.csv"
    f["dangling"] = d / "dangling.csv"
    f["dangling"].symlink_to(d / "nowhere.csv")
    f["afile"] = d / "afile"
    f["afile"].write_text("x")
    f["bad_toml"] = d / "bad.toml"
    f["bad_toml"].write_text("[vehicle\nname = 'x'\n")
    f["nan_csv"] = d / "nan.csv"
    f["nan_csv"].write_text("time_s,speed_kmh\n0,nan\n1,inf\n2,-1e300\n")
    return f


NUMBERS = ["nan", "inf", "-inf", "-1e300", "1e300", "0", "-1", "1e-9", "", "x", "1e9"]
STRINGS = ["", "nan", "x" * 5000, "[bold]x[/bold]", "../../../etc/passwd", "a=b", "-", "udds", "NoSuch*", "\x00"]
FILE_KEYS = ["empty", "binary", "header_only", "dir", "missing", "dangling", "bad_toml", "nan_csv", "afile"]
OUT_KINDS = ["dir", "under_file", "bad_suffix", "dangling_link", "deep_missing"]


def _hostile_output(kind: str, ws: dict[str, Path], d: Path, name: str) -> str:
    if kind == "dir":
        return str(ws["dir"])
    if kind == "under_file":
        return str(ws["afile"] / f"{name}.csv")
    if kind == "bad_suffix":
        return str(d / f"{name}.unknownsuffix")
    if kind == "dangling_link":
        return str(ws["dangling"])  # written through: the link's target appears, the link stays
    return str(d / "new" / "deeper" / f"{name}.csv")  # missing folders: created, or refused and not left


def _hostile(param, choice: int, ws: dict[str, Path], d: Path) -> list[str]:
    """One hostile value (as command-line words) for ``param``; ``choice`` picks it."""
    name = param.name or "x"
    if _is_flag(param):
        return [param.opts[0]]
    kind = _kind(param)
    if name in OUTPUT_PARAMS:
        value = _hostile_output(OUT_KINDS[choice % len(OUT_KINDS)], ws, d, name)
    elif kind in ("float", "int"):
        value = NUMBERS[choice % len(NUMBERS)]
    elif kind == "path" or choice % 2 == 0:
        value = str(ws[FILE_KEYS[choice % len(FILE_KEYS)]])
    else:
        value = STRINGS[choice % len(STRINGS)]
    if _is_argument(param):
        return [value]
    return [param.opts[0], value]


def _baseline(command: str, ws: dict[str, Path], d: Path) -> dict[str, list[str]]:
    """Valid words for the required parameters of ``command`` (by parameter name)."""
    out_name = {
        "dataset": "d.parquet",
        "import": "i.parquet",
        "calibrate": "c.toml",
        "vehicle new": "v.toml",
        "vehicle import fastsim": "v.toml",
        "fit map": "maps",
    }.get(command, "out.csv")
    base = {
        "vehicle": ["--vehicle", "renault-zoe-q210"],
        "out": ["--out", str(d / out_name)],
        "logs": [str(ws["log"])],
        "file": [str(ws["fit"])],
        "x": ["--x", "x"],
        "y": ["--y", "y"],
        "param": ["--param", "cda_m2=0.6,0.7"],
        "soc": ["--soc", "80"],
        "route": [str(ws["gpx"])],
        "chargers": ["--chargers", str(ws["chargers"])],
        "mass_kg": ["--mass-kg", "1500"],
        "motor_kw": ["--motor-kw", "80"],
        "motor_nm": ["--motor-nm", "220"],
        "battery_kwh": ["--battery-kwh", "40"],
        "voltage_v": ["--voltage-v", "360"],
    }
    if command in ("vehicle show",):
        base["name"] = ["renault-zoe-q210"]
    elif command == "cycles show":
        base["name"] = [str(ws["trip"])]
    elif command == "vehicle new":
        base["name"] = ["--name", "Car"]
    elif command == "vehicle import fastsim":
        base["source"] = [str(REPO / "tests" / "data" / "fastsim" / "tiny_bev.yaml")]
    return base


def _case_args(command: str, draws: list[tuple[int, int]], ws: dict[str, Path], d: Path) -> tuple[list[str], set]:
    cmd = COMMANDS[command]
    params = _params(cmd)
    base = _baseline(command, ws, d)
    words: dict[str, list[str]] = {}
    for p in params:
        if p.required:
            if p.name not in base:
                raise AssertionError(f"{command}: no baseline for the required parameter '{p.name}'")
            words[p.name] = base[p.name]
    if command == "predict":
        words["trip"] = [str(ws["trip"])]
    if command == "simulate":
        words["cycle"] = ["--cycle", "udds"]
    chosen = set()
    if params:
        if command in HEAVY:  # the first hostile value goes to an input checked before any work
            early = [p for p in params if p.name in ("vehicle", "out", "grid", "logs", "route", "chargers")]
            draws = [(params.index(early[draws[0][0] % len(early)]), draws[0][1]), *draws[1:]]
        for i, (k, choice) in enumerate(draws):
            p = params[k % len(params)]
            if p.name in chosen:
                continue
            chosen.add(p.name)
            if i == 0 and command in HEAVY:  # a value that must be refused, never a valid one
                bad = str(ws["afile"] / "x.csv") if p.name in OUTPUT_PARAMS else str(ws[FILE_KEYS[choice % 9]])
                value = [bad] if _is_argument(p) else [p.opts[0], bad]
            else:
                value = _hostile(p, choice, ws, d)
            if _is_argument(p) and p.name in words and p.nargs == -1:
                words[p.name] = value + words[p.name]
            else:
                words[p.name] = value
    args = command.split()
    for p in params:  # options first, arguments after "--" (a hostile value may start with "-")
        if not _is_argument(p) and p.name in words:
            args += words[p.name]
    positional = [w for p in params if _is_argument(p) and p.name in words for w in words[p.name]]
    if positional:
        args += ["--", *positional]
    return args, chosen


# ------------------------------------------------------------------------------------------------
# running a case


def invoke(args: list[str], env: dict[str, str] | None = None) -> tuple[int, str, str]:
    """Run the command line's entry point in process: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    old_argv, old_env = sys.argv, dict(os.environ)
    sys.argv = ["evenergy", *args]
    os.environ.pop("EVENERGY_DEBUG", None)
    os.environ.update(env or {})
    code = 0
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                cli_app.main()
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        sys.argv = old_argv
        os.environ.clear()
        os.environ.update(old_env)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return code, out.getvalue(), err.getvalue()


def snapshot(d: Path) -> dict[str, tuple]:
    snap = {}
    for root, dirs, files in os.walk(d):
        for n in dirs + files:
            p = Path(root) / n
            st_ = p.lstat()
            snap[str(p.relative_to(d))] = (st_.st_mode, st_.st_size if not p.is_dir() else 0, st_.st_mtime_ns)
    return snap


NON_FINITE = re.compile(r"(?<![\w.])(nan|NaN|-?inf|-?Infinity)(?![\w])")


def check_outcome(args: list[str], code: int, out: str, err: str, before: dict, after: dict, outputs: set) -> str:
    """Assert the contract of one case; returns its outcome."""
    where = f"evenergy {' '.join(args)}"
    assert "Traceback" not in err and "Traceback" not in out, f"{where}: traceback\n{err}"
    assert code != 70, f"{where}: internal error\n{err}"
    if code == 0:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert all(ln.startswith(("note:", "warning:")) for ln in lines), f"{where}: stderr on success\n{err}"
        assert not NON_FINITE.search(out), f"{where}: non-finite value printed\n{out[-2000:]}"
        changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
        stray = {k for k in changed if not any(k == o or k.startswith(o + os.sep) or o.startswith(k) for o in outputs)}
        assert not stray, f"{where}: wrote outside its outputs: {sorted(stray)}"
        return "ok"
    if code == 1 and args[:2] == ["fit", "curve"] and "did not converge" in err:
        return "not converged"  # documented: the result is printed, then status 1 with a warning
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), f"{where}: expected one error line, found\n{err}"
    assert after == before, f"{where}: failed but changed files: {sorted(set(after) ^ set(before))}"
    return "error"


def _outputs_of(args: list[str], d: Path) -> set:
    outs = set()
    for k, w in enumerate(args[:-1]):
        if w in ("--out", "--plot", "--save", "--report", "--plot-dir"):
            p = Path(args[k + 1])
            with contextlib.suppress(ValueError):
                outs.add(str(Path(os.path.realpath(p)).relative_to(os.path.realpath(d))))
                outs.add(str(p.relative_to(d)))
    return outs


# ------------------------------------------------------------------------------------------------
# the fuzz


def test_every_command_is_enumerated():
    # the enumeration found the command groups' members too (a new command is fuzzed automatically)
    assert {"simulate", "predict", "vehicle show", "cycles show", "fit curve", "fit map", "reproduce"} <= set(COMMANDS)
    assert len(COMMANDS) >= 17


@pytest.mark.parametrize("command", sorted(COMMANDS))
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(draws=st.lists(st.tuples(st.integers(0, 60), st.integers(0, 60)), min_size=1, max_size=3))
def test_fuzz_command(command, draws):
    with tempfile.TemporaryDirectory(prefix="evenergy-fuzz-") as tmp:
        d = Path(tmp)
        ws = _make_workspace(d)
        args, _ = _case_args(command, draws, ws, d)
        before = snapshot(d)
        with _no_serving():
            code, out, err = invoke(args)
        after = snapshot(d)
        outcome = check_outcome(args, code, out, err, before, after, _outputs_of(args, d))
        CASES[(command, outcome)] += 1


@contextlib.contextmanager
def _no_serving():
    """``serve`` with options it accepts returns at once instead of serving until stopped (the fuzz is
    about the options; tests/web drives the running server)."""
    try:
        import uvicorn
    except ImportError:
        yield
        return
    served = []
    with mock.patch.object(uvicorn, "run", lambda app, **kw: served.append(kw)):
        yield


# ------------------------------------------------------------------------------------------------
# fault injection


@pytest.fixture()
def work(tmp_path):
    return tmp_path, _make_workspace(tmp_path)


def _one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


WRITERS = [
    lambda d, ws, out: ["simulate", "--cycle", "udds", "--out", out],
    lambda d, ws, out: ["predict", str(ws["trip"]), "--out", out],
    lambda d, ws, out: ["predict", "--segments", str(ws["seg"]), "--out", out],
    lambda d, ws, out: ["sweep", "--param", "cda_m2=0.6,0.7", "--out", out],
    lambda d, ws, out: ["import", str(ws["log"]), "--out", out.replace(".csv", ".parquet")],
    lambda d, ws, out: ["cycles", "show", "udds", "--plot", out.replace(".csv", ".png")],
    lambda d, ws, out: [
        "fit",
        "curve",
        str(ws["fit"]),
        "--x",
        "x",
        "--y",
        "y",
        "--model",
        "poly1",
        "--save",
        out.replace(".csv", ".json"),
    ],
    lambda d, ws, out: [
        "vehicle",
        "new",
        "--name",
        "Car",
        "--mass-kg",
        "1500",
        "--motor-kw",
        "80",
        "--motor-nm",
        "220",
        "--battery-kwh",
        "40",
        "--voltage-v",
        "360",
        "--cd",
        "0.3",
        "--area-m2",
        "2.3",
        "--out",
        out.replace(".csv", ".toml"),
    ],
]


#: the writers run to the write itself under a patched writer (the costly faults): one per kind of file
DEEP = {0, 4, 6, 7}
FAULTS = [
    (fault, w)
    for fault in ("out_is_dir", "parent_is_file", "read_only", "disk_full")
    for w in range(len(WRITERS))
    if fault in ("out_is_dir", "parent_is_file") or w in DEEP
]


@pytest.mark.parametrize("fault, writer", FAULTS)
def test_write_faults_end_in_one_line_and_leave_nothing(work, writer, fault, monkeypatch):
    d, ws = work
    out = str(ws["afile"] / "result.csv") if fault == "parent_is_file" else str(d / "result.csv")
    args = WRITERS[writer](d, ws, out)
    if fault == "out_is_dir":
        Path(args[-1]).mkdir()
    if fault in ("read_only", "disk_full"):
        code_err = errno.EROFS if fault == "read_only" else errno.ENOSPC
        real_os = os

        class _Os:
            def __getattr__(self, name):
                return getattr(real_os, name)

            def replace(self, src, dst):
                raise OSError(code_err, os.strerror(code_err), str(dst))

        monkeypatch.setattr(io_mod, "os", _Os())
    before = snapshot(d)
    code, stdout, err = invoke(args)
    line = _one_error(err)
    assert code != 0
    if fault in ("read_only", "disk_full"):
        assert os.strerror(code_err) in line
    assert snapshot(d) == before
    CASES[("fault " + fault, "error")] += 1


def test_a_full_small_tmpfs_ends_in_one_line(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(mnt)], capture_output=True)
    except OSError:
        pytest.skip("no mount command")
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode(errors='replace').strip()}")
    try:
        code, _, err = invoke(["simulate", "--cycle", "wltc3b", "--out", str(mnt / "ts.csv")])
        assert code != 0 and "No space left on device" in _one_error(err)
        assert list(mnt.iterdir()) == []
        CASES[("fault tmpfs full", "error")] += 1
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_a_failure_halfway_through_reproduce_keeps_the_old_report(tmp_path, monkeypatch):
    rep = importlib.import_module("evenergy.report.reproduction")
    out = tmp_path / "results"
    out.mkdir()
    (out / "report.html").write_text("the good report")
    (out / "cycles.png").write_text("the good figure")

    def broken(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(out / "dataset.parquet"))

    # the vehicle, cycles and profiles sections write their figures; then the dataset fails
    monkeypatch.setattr(rep, "_dataset_section", broken)
    before = snapshot(tmp_path)
    code, _, err = invoke(["reproduce", "--out", str(out), "--quick"])
    assert code == 1 and "No space left on device" in _one_error(err)
    assert snapshot(tmp_path) == before
    CASES[("fault reproduce halfway", "error")] += 1


def test_a_failure_halfway_through_fit_map_keeps_the_old_maps(tmp_path):
    maps = importlib.import_module("evenergy.report.maps")
    out = tmp_path / "maps"
    out.mkdir()
    (out / "map_exp2.json").write_text("old map")
    written = []

    def good(text):
        def write(p):
            Path(p).write_text(text)
            written.append(p)

        return write

    def broken(p):
        raise OSError(errno.ENOSPC, "No space left on device", str(p))

    outputs = [(good("a"), out / "map_exp2.json"), (good("b"), out / "fit_x.json"), (broken, out / "tables.txt")]
    before = snapshot(tmp_path)
    with pytest.raises(OSError):
        maps._write_all(outputs, out, None)
    assert len(written) == 2  # the failure came halfway
    assert snapshot(tmp_path) == before
    maps._write_all(outputs[:2], out, None)
    assert (out / "map_exp2.json").read_text() == "a" and (out / "fit_x.json").read_text() == "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["maps"]
    CASES[("fault fit map halfway", "error")] += 1


def _slow_command(d: Path) -> list[str]:
    grid = d / "g.toml"
    grid.write_text("[mass_kg]\nmin = 1500.0\nmax = 2500.0\nstep = 0.5\n")  # some tens of seconds
    return [sys.executable, "-m", "evenergy.cli", "dataset", "--grid", str(grid), "--out", str(d / "d.parquet")]


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_write_leaves_nothing_and_says_so(tmp_path, sig, code):
    env = dict(os.environ, PYTHONPATH=str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("EVENERGY_DEBUG", None)
    proc = subprocess.Popen(
        _slow_command(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path
    )
    # the signal goes when the temporary output appears (the write in progress), or 8 s after the
    # start at the latest (the build under way): either way nothing may be left
    limit = time.monotonic() + 8.0
    while time.monotonic() < limit and proc.poll() is None:
        if any(p.name.startswith(".d.parquet.") for p in tmp_path.iterdir()):
            break
        time.sleep(0.02)
    if proc.poll() is not None:
        pytest.skip("the command ended before the signal could be sent")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert _one_error(err).startswith("error: interrupted, nothing written")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.toml"]
    CASES[(f"fault {signal.Signals(sig).name}", "error")] += 1
