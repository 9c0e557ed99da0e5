"""``ahv reproduce``: files, report == summary, the report in a headless browser, failures and interrupts.

One ``ahv reproduce --quick`` subprocess serves the file, consistency and browser tests (module fixture).
The browser tests need Debian's ``chromium`` (installed by ``.ci/run``): without it they are skipped locally
and fail when ``CI=true``.
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from ahv.report import reproduce as rp
from ahv.report.formatting import cell_text, iter_leaves, path_text
from ahv.report.paper import DUPLICATED_ROW_MARK

SCENARIOS = ("fig3", "fig4", "fig2a", "fig2b", "fig2c")


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """A ``--quick`` run into a directory that does not exist yet (it must be created, with its parent)."""
    out = tmp_path_factory.mktemp("reproduce") / "new" / "reproduction"
    r = run_cli("reproduce", "--quick", "--out", str(out), "--json")
    return out, r


@pytest.fixture(scope="module")
def summary(quick):
    out, r = quick
    assert r.returncode == 0, r.stderr
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


class _Cells(HTMLParser):
    """Collects ``data-path`` -> text, ``data-id`` row ids, table rows and ``<img src>`` of an HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: dict[str, str] = {}
        self.row_ids: set[str] = set()
        self.n_rows = 0
        self.images: list[str] = []
        self._open: list[tuple[str, str, list[str]]] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr":
            self.n_rows += 1
            if "data-id" in a:
                self.row_ids.add(a["data-id"])
        if tag == "img":
            self.images.append(a.get("src", ""))
        if "data-path" in a:
            self._open.append((tag, a["data-path"], []))

    def handle_data(self, data):
        for _, _, parts in self._open:
            parts.append(data)

    def handle_endtag(self, tag):
        if self._open and self._open[-1][0] == tag:
            _, path, parts = self._open.pop()
            self.cells[path] = "".join(parts)


def parse(text: str) -> _Cells:
    p = _Cells()
    p.feed(text)
    p.close()
    return p


def numeric_leaves(summary):
    for path, parent, key in iter_leaves(summary):
        value = parent[key]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            yield path, parent, key


def test_quick_run_writes_every_file(quick, summary):
    out, r = quick
    stdout = json.loads(r.stdout)  # stdout is exactly one JSON object
    assert stdout["complete"] is True and stdout["mode"] == "quick"
    assert all(status == "done" for status in stdout["tasks"].values())
    assert "force_table" not in stdout["tasks"]  # --quick simulates on the direct kernel: no table needed
    assert summary["complete"] and not summary["interrupted"]
    expected = {"report.html", "summary.json", "figures/fig3.png", "figures/fig4.png", "figures/fig2.png"}
    expected.add("figures/envelope.png")
    expected |= {f"timeseries/{n}.{ext}" for n in SCENARIOS for ext in ("nc", "csv")}
    assert expected <= set(summary["files"])
    for rel in summary["files"]:
        assert (out / rel).is_file() and (out / rel).stat().st_size > 0, rel
    assert not list(out.rglob("*.tmp")), "temporary files left behind"
    from ahv.sim.results import SimResult

    r3 = SimResult.from_netcdf(out / "timeseries" / "fig3.nc")
    assert r3.status == "ok" and r3.t[-1] == pytest.approx(rp.QUICK_DURATION_S)
    header = (out / "timeseries" / "fig3.csv").read_text(encoding="utf-8").splitlines()
    assert any(line.startswith("t [s],V [m/s],") for line in header[:40])


def test_summary_rows_carry_paper_ours_deviation_tolerance_and_marks(summary):
    rows = summary["table1"]["rows"]
    assert len(rows) == 3 * (3 + 5)  # three paper rows, rigid 3 and flexible 5 quantities
    tolerances = {
        "alpha [deg]": 0.2,
        "delta_e [deg]": 0.5,
        "Phi [-]": 0.01,
        "eta_f [-]": 10.0,
        "eta_a [-]": 10.0,
    }
    for row in rows:
        assert {"paper", "ours", "deviation", "tolerance", "mark"} <= set(row)
        if row["condition"].startswith("Ma 8"):
            assert row["tolerance"] == tolerances[row["quantity"]]
            assert row["mark"] == ("pass" if abs(row["deviation"]) <= row["tolerance"] else "miss")
        else:
            assert row["mark"] == DUPLICATED_ROW_MARK and row["tolerance"] is None
    m8 = {(r["model"], r["quantity"]): r for r in rows if r["condition"].startswith("Ma 8")}
    assert m8[("rigid", "alpha [deg]")]["paper"] == 3.695
    assert m8[("flexible", "eta_f [-]")]["paper"] == 6.3035
    t2 = summary["table2"]["rows"]
    assert {r["model"] for r in t2} == {"rigid", "WCFDM (weak)", "SCFDM (strong)"}
    for row in t2:
        assert row["tolerance"] == (3.0 if row["model"].startswith("WCFDM") else 10.0)
        if row["deviation"] is not None and not row["note"]:
            assert row["mark"] == ("pass" if abs(row["deviation"]) <= row["tolerance"] else "miss")
    counts = summary["counts"]["total"]
    assert counts["miss"] > 0  # the model misses several targets and the report says so
    for fig in ("fig3", "fig4", "fig2"):
        checks = summary["figures"][fig]["checks"]
        assert checks and all(c["mark"] in ("pass", "miss", "info", "not run") for c in checks)
    prov = summary["provenance"]
    assert prov["ahv_version"] and prov["git_revision"] and len(prov["vehicle_hash"]) == 64
    assert prov["mode"] == "quick" and "direct" in prov["quick_changes"]
    assert all(t["seconds"] is not None for t in summary["tasks"])


def test_every_number_in_the_summary_is_in_the_report_formatted_the_same(quick, summary):
    out, _ = quick
    page = parse((out / "report.html").read_text(encoding="utf-8"))
    checked = 0
    for path, parent, key in numeric_leaves(summary):
        where = path_text(path)
        assert where in page.cells, f"{where} = {parent[key]!r} is not shown in report.html"
        assert page.cells[where] == cell_text(parent, key), where
        checked += 1
    assert checked > 200
    # and the marks and statuses, too
    for section in ("table1", "table2"):
        for i, row in enumerate(summary[section]["rows"]):
            assert page.cells[path_text((section, "rows", i, "mark"))] == row["mark"]
            assert row["id"] in page.row_ids


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None and Path("/usr/bin/chromium").exists():
        found = "/usr/bin/chromium"
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is not installed (CI installs it in .ci/run)")
        pytest.skip("chromium is not installed")
    return found


def _chromium_run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
    ]  # fmt: skip
    return subprocess.run([_chromium(), *flags, *args], capture_output=True, text=True, timeout=120)


def test_report_in_headless_chromium_screenshot_is_not_blank(quick, tmp_path):
    import matplotlib.image

    out, _ = quick
    shot = tmp_path / "report.png"
    url = (out / "report.html").resolve().as_uri()
    r = _chromium_run(tmp_path, f"--screenshot={shot}", "--window-size=1280,4000", url)
    assert shot.is_file() and shot.stat().st_size > 0, r.stderr[-2000:]
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[0] >= 1000 and pixels.shape[1] >= 1000
    gray = pixels[..., :3].mean(axis=2)
    assert gray.std() > 0.05  # text, tables and figures, not a blank page
    assert (gray < 0.5).mean() > 0.005  # some dark ink


def test_report_in_headless_chromium_dom_has_tables_and_loaded_images(quick, summary, tmp_path):
    import matplotlib.image

    out, _ = quick
    r = _chromium_run(tmp_path, "--dump-dom", (out / "report.html").resolve().as_uri())
    assert r.returncode == 0, r.stderr[-2000:]
    dom = parse(r.stdout)
    for section in ("table1", "table2"):
        ids = {row["id"] for row in summary[section]["rows"]}
        assert ids <= dom.row_ids, f"{section} rows missing from the DOM"
    assert dom.n_rows > 100
    pngs = [src for src in dom.images if src.startswith("data:image/png;base64,")]
    # the envelope map, Fig. 3, Fig. 4, Fig. 2, the paper-matched plant's Figs. 3-4, "Beyond the paper" and
    # its "Tuned" fig3 (the quick run has no hold-out figure)
    assert len(pngs) == 8 == len(dom.images)
    for src in pngs:
        data = base64.b64decode(src.split(",", 1)[1], validate=True)
        image = matplotlib.image.imread(io.BytesIO(data), format="png")
        assert image.shape[0] > 100 and image.shape[1] > 100
        assert float(np.std(image[..., :3])) > 0.01
    # the numbers survive the browser's parse too
    for path, parent, key in numeric_leaves(summary["table1"]):
        assert dom.cells[path_text(("table1", *path))] == cell_text(parent, key)


def test_unwritable_output_directory_gives_one_line_and_nonzero_exit(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    r = run_cli("reproduce", "--quick", "--out", str(blocker / "reproduction"), timeout=60)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahv: error: cannot write the output directory"), r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes to read-only dirs")
def test_read_only_output_directory_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(rp.InputError, match="cannot write the output directory"):
            rp.prepare_output_dir(ro)
    finally:
        ro.chmod(0o755)


def test_missing_output_directory_is_created(tmp_path):
    target = tmp_path / "x" / "y"
    assert rp.prepare_output_dir(target) == target.absolute()
    assert (target / "figures").is_dir() and (target / "timeseries").is_dir()


def test_interrupted_run_keeps_the_finished_parts(tmp_path, monkeypatch):
    def interrupt(ctx):
        raise KeyboardInterrupt

    monkeypatch.setitem(rp._TASK_FUNCS, "table2", interrupt)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce(out, quick=True, only=["table1", "table2", "fig3"])
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    status = {t["name"]: t["status"] for t in summary["tasks"]}
    assert status == {"table1": "done", "table2": "interrupted", "fig3": "not run"}
    assert summary["interrupted"] and not summary["complete"]
    assert len(summary["table1"]["rows"]) == 24 and summary["table2"] is None
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Interrupted" in html and "table2, fig3" in html


def test_ctrl_c_is_deferred_to_the_next_safe_point(tmp_path, monkeypatch):
    """The first SIGINT only sets a flag: the task's code runs on to its next checkpoint, never interrupted
    inside a library call."""
    reached = []

    def task(ctx):
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C in the middle of a step
        time.sleep(0.05)
        reached.append("after the signal")  # still runs: no KeyboardInterrupt mid-step
        ctx.checkpoint()
        reached.append("after the checkpoint")

    monkeypatch.setitem(rp._TASK_FUNCS, "table2", task)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce(out, quick=True, only=["table1", "table2", "fig3"])
    assert reached == ["after the signal"]
    status = {t["name"]: t["status"] for t in json.loads((out / "summary.json").read_text())["tasks"]}
    assert status == {"table1": "done", "table2": "interrupted", "fig3": "not run"}
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is restored


def test_failing_task_is_recorded_and_the_others_still_run(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from ahv.cli import app

    def broken(ctx):
        raise RuntimeError("deliberately\nbroken")

    monkeypatch.setitem(rp._TASK_FUNCS, "table1", broken)
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["reproduce", "--out", str(out), "--only", "table1", "--only", "table2"])
    assert result.exit_code == 1
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    tasks = {t["name"]: t for t in summary["tasks"]}
    assert tasks["table1"]["status"] == "failed"
    assert tasks["table1"]["error"] == "RuntimeError: deliberately broken"
    assert tasks["table2"]["status"] == "done" and summary["table2"]["rows"]
    assert (out / "report.html").is_file() and not summary["complete"]


def test_ctrl_c_during_a_run_exits_130_and_marks_the_unfinished_tasks(tmp_path):
    out = tmp_path / "run"
    args = ["reproduce", "--quick", "--out", str(out), "--only", "table1", "--only", "fig3", "--only", "fig4"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "ahv", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:  # wait until table1 is done, then interrupt
            try:
                tasks = json.loads((out / "summary.json").read_text(encoding="utf-8"))["tasks"]
            except (OSError, ValueError, KeyError):
                tasks = []
            if any(t["name"] == "table1" and t["status"] == "done" for t in tasks):
                break
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    status = {t["name"]: t["status"] for t in summary["tasks"]}
    if proc.returncode == 0:  # the machine was fast enough to finish first: nothing to interrupt
        pytest.skip("the run finished before the interrupt arrived")
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert status["table1"] == "done" and summary["table1"]["rows"]
    assert summary["interrupted"] and not summary["complete"]
    assert any(s in ("interrupted", "not run") for s in status.values())
    assert (out / "report.html").is_file()


@pytest.mark.slow
def test_tuned_comparison_flies_the_same_plants_and_the_corners_the_verdict_tests_pin(tmp_path):
    """The report's "Tuned" part: the fig4 corners as tests/test_verdicts.py and docs/tuning.md count them
    (paper's gains 3 of 8, ptsmc-robust 6 of 8, ptsmc_plus 8 of 8), a hold-out that is the first runs of the
    ptsmc-robust study's hold-out (same dispersed plants for the three controllers), and every number of the
    section on the page."""
    from ahv.campaign.config import load_campaign
    from ahv.campaign.plan import sample_values
    from ahv.campaign.store import open_results
    from ahv.tune.spec import load_spec

    out = tmp_path / "r"
    s = rp.reproduce(out, only=["tuned"], calibration=None, tuned_runs=3)
    assert [t["status"] for t in s["tasks"]] == ["done"], s["tasks"]
    t = s["tuned"]
    assert t["corners_passed"] == {"paper": 3, "robust": 6, "plus": 8} and t["corners_total"] == 8
    seed = load_spec("ptsmc-robust").holdout.seed
    assert t["holdout_seed"] == seed == 7 and t["holdout_runs"] == 3
    camp = load_campaign("fig4-mc")
    study_holdout = sample_values(camp, 1000, seed)[:3]  # the study's hold-out of 1000 runs, its first 3
    names = [d.param for d in camp.dispersion]
    rates = {}
    for key, name in (("paper", "fig4-mc"), ("robust", "fig4-mc"), ("plus", "fig4-mc-plus")):
        with open_results(out / "campaigns" / "tuned" / f"{key}-{name}") as ds:
            flown = np.stack([ds[n].values for n in names], axis=1)
            rates[key] = float(ds["passed"].values.mean())
        np.testing.assert_array_equal(flown, study_holdout)
    assert {k: t["holdout_rows"][0][k] for k in rates} == rates
    assert sum(r["runs"] for r in t["margin_rows"]) == 3
    assert {"figures/tuned_fig3.png", "figures/tuned_holdout.png"} <= set(s["files"])
    page = parse((out / "report.html").read_text(encoding="utf-8"))
    shown = 0
    for path, parent, key in iter_leaves(t):
        if path and path[0] in ("labels", "campaigns", "fig3_scenarios", "fig3_statuses"):
            continue  # column headings and notes
        if key in ("fig3_png", "holdout_png"):
            continue  # the embedded figures
        where = path_text(("tuned", *path))
        assert page.cells.get(where) == cell_text(parent, key), where
        shown += 1
    assert shown > 60


def test_tuned_background_failure_names_its_log_and_close_stops_a_running_child(tmp_path):
    """The tuned campaigns' child process (ahv.report.tuned.Background): a failing child raises in the
    report with the last line of its log (kept on disk); ``close()`` stops a child still flying."""
    from ahv.report.tuned import Background

    bad = Background(tmp_path / "bad", 0, "nonsense")  # not a force source: the overrides refuse it
    with pytest.raises(RuntimeError, match=r"campaigns failed .*log\.txt\): .*nonsense"):
        bad.wait()
    assert "nonsense" in bad.log_path.read_text()
    running = Background(tmp_path / "run", 1000, None)
    running.close()
    assert not running.child.running


def test_background_child_wait_returns_when_its_file_appears_and_table_builds_skip_cached_tables(tmp_path):
    """ahv.report.background: the report waits for a table until its file exists, not for the child's end
    (it may go on to build the next table); a plant whose table is cached starts no child."""
    from ahv.forces.model import ForceModel
    from ahv.report.background import Child, TableBuilds
    from ahv.table import cached_table

    target = tmp_path / "table.nc"
    code = (
        "import pathlib, sys, time; time.sleep(0.3); pathlib.Path(sys.argv[1]).write_text('x'); "
        "time.sleep(60)"
    )
    child = Child(code, [str(target)], tmp_path / "log.txt")
    t0 = time.monotonic()
    try:
        assert child.wait(until=target.exists) is None and target.exists()  # returned while still running
        assert time.monotonic() - t0 < 30
    finally:
        child.close()
    assert not child.running
    cached_table(ForceModel(), progress=False)  # the default table, cached (built once per machine)
    assert TableBuilds({"force_table": (ForceModel(), "-")}, tmp_path / "builds.txt").child is None
