"""`mira report` / `mira analyze`: one self-contained HTML page, checked in headless Chromium.

The browser test uses the first Chromium it finds (`find_browser`): $MIRA_BROWSER, a Chromium
on PATH, or one that playwright downloaded (`make browser` as a user, into .venv/browsers, or
playwright's own cache). Without one it is skipped, with the reason in pytest's summary (`-rs`);
with MIRA_REQUIRE_BROWSER=1 (CI, after `make browser` as root) it fails instead.
"""

import glob
import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from _cli import run

from mira.analysis.tables import Table
from mira.report import ReportInputs, render_report
from mira.report.large_differences import row_mark

REPO = Path(__file__).resolve().parents[2]
BROWSER_ENV = "MIRA_BROWSER"
REQUIRE_ENV = "MIRA_REQUIRE_BROWSER"
PATH_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable",
              "chrome-headless-shell", "headless_shell")
PLAYWRIGHT_DIRS = (REPO / ".venv" / "browsers", Path.home() / ".cache" / "ms-playwright")
PLAYWRIGHT_BINARIES = ("chromium_headless_shell-*/chrome-*/chrome-headless-shell",
                       "chromium_headless_shell-*/chrome-*/headless_shell",
                       "chromium-*/chrome-linux*/chrome")


def find_browser() -> str | None:
    """A headless-capable Chromium: $MIRA_BROWSER, on PATH, or a playwright download."""
    named = os.environ.get(BROWSER_ENV)
    if named:
        return shutil.which(named)
    for name in PATH_NAMES:
        if shutil.which(name):
            return shutil.which(name)
    roots = [Path(os.environ["PLAYWRIGHT_BROWSERS_PATH"])] if os.environ.get(
        "PLAYWRIGHT_BROWSERS_PATH") else []
    for root in (*roots, *PLAYWRIGHT_DIRS):
        for pattern in PLAYWRIGHT_BINARIES:
            found = sorted(p for p in glob.glob(str(root / pattern)) if os.access(p, os.X_OK))
            if found:
                return found[-1]
    return None


def no_browser_reason() -> str:
    """Why the browser test cannot run here, and how to give it a browser."""
    named = os.environ.get(BROWSER_ENV)
    where = (f"${BROWSER_ENV}={named} is not an executable" if named else
             f"no {', '.join(PATH_NAMES[:3])} on PATH and no playwright Chromium in "
             f"{', '.join(str(d) for d in PLAYWRIGHT_DIRS)}")
    return (f"no headless Chromium: {where}; `make browser` installs one (as root Debian's "
            f"chromium, as a user playwright's download, which needs the internet), or set "
            f"${BROWSER_ENV}")


CHROMIUM = find_browser()

CHECK = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var tables = Array.prototype.slice.call(document.querySelectorAll('table'));
  var out = {tables: tables.length,
             tables_shown: tables.filter(function (t) { return t.offsetHeight > 0; }).length,
             rows: document.querySelectorAll('tbody tr').length,
             images: imgs.length,
             images_ok: imgs.filter(function (i) {
               return i.complete && i.naturalWidth > 0; }).length,
             errors: window.__errors};
  var pre = document.createElement('pre'); pre.id = 'result';
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});
</script>"""
TRAP = ("<script>window.__errors = []; window.onerror = function (m) { window.__errors.push("
        "String(m)); }; document.addEventListener('error', function (e) { window.__errors.push("
        "'load error: ' + (e.target.tagName || '?')); }, true);</script>")


def _chromium(*args, cwd):
    """Run headless Chromium (own profile in ``cwd``); its completed process."""
    cmd = [CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
           "--disable-dev-shm-usage", f"--user-data-dir={cwd / 'profile'}", *map(str, args)]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=180,
                          check=False)


def _smoke_report(capsys, tmp_path):
    """Run the smoke campaign into tmp_path, analyse it and write its report; the paths."""
    dirs = ["--experiments-dir", REPO / "experiments", "--manifests-dir", REPO / "manifests",
            "--results-dir", tmp_path / "results"]
    code, out, err = run(["run", "smoke", "--no-memory", *dirs], capsys)
    assert code == 0, err
    code, out, err = run(["analyze", "smoke", *dirs], capsys)
    assert code == 0, err
    default = tmp_path / "results" / "smoke" / "report.html"
    assert f"report: {default}" in out and default.stat().st_size > 0
    target = tmp_path / "out" / "smoke.html"
    code, out, err = run(["report", "smoke", "--out", target, *dirs], capsys)
    assert code == 0 and "wrote" in out, err
    return default, target


def _self_contained(page: str) -> None:
    """No network: every src/href is a data: URI or a fragment, no http(s) anywhere."""
    assert not re.search(r"https?://", page)
    assert "<link" not in page and "<script" not in page and "@import" not in page
    for attr, value in re.findall(r'\b(src|href)\s*=\s*"([^"]*)"', page):
        assert value.startswith("data:" if attr == "src" else "#"), (attr, value[:60])
    for value in re.findall(r"url\(([^)]*)\)", page):
        assert value.strip("'\"").startswith("data:"), value


def test_smoke_report_is_self_contained_and_renders(capsys, tmp_path):
    default, target = _smoke_report(capsys, tmp_path)
    page = target.read_text(encoding="utf-8")
    assert page == default.read_text(encoding="utf-8")
    _self_contained(page)
    tables = len(re.findall(r"<table>", page))
    images = len(re.findall(r'<img src="data:image/png;base64,', page))
    for name in ("table3_topology_success", "table4_pairwise_effects", "resource_compliance",
                 "clearance", "paper_vs_ours"):
        assert f'id="t-{name}"' in page
    assert tables == 5 and images == 2
    assert "Smoke: Exp.9 in miniature" in page and "64 used, 64 expected, 0 missing" in page
    assert 'class="clean"' in page and "manifest_sha256" in page
    sha = re.search(r"^manifest_sha256: (\w+)", (REPO / "manifests" / "smoke" /
                                                  "manifest.yaml").read_text(), re.M).group(1)
    assert sha in page and "runs over 64" not in page and "over 64 runs" in page
    assert "Holm" in page and "large" in page          # the verdict rule notes, the marks

    if CHROMIUM is None:
        if os.environ.get(REQUIRE_ENV):
            pytest.fail(f"{REQUIRE_ENV} is set, but: {no_browser_reason()}")
        pytest.skip(no_browser_reason())
    check = tmp_path / "check.html"
    check.write_text(page.replace("<head>", "<head>" + TRAP, 1)
                     .replace("</body>", CHECK + "</body>", 1), encoding="utf-8")
    proc = _chromium("--virtual-time-budget=5000", "--dump-dom", check.as_uri(), cwd=tmp_path)
    found = re.search(r'<pre id="result">(.*?)</pre>', proc.stdout, re.S)
    assert found, proc.stderr[-2000:]
    result = json.loads(html.unescape(found.group(1)))
    assert result["errors"] == [], result
    assert result["tables"] == result["tables_shown"] == tables, result
    assert result["images"] == result["images_ok"] == images, result
    assert result["rows"] > 20, result
    shot = tmp_path / "report.png"
    proc = _chromium(f"--screenshot={shot}", "--window-size=1280,2400", "--hide-scrollbars",
                     target.as_uri(), cwd=tmp_path)
    assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", proc.stderr[-2000:]


def _inputs(frame: pd.DataFrame, **kw) -> ReportInputs:
    table = Table("paper_vs_ours", "a <b>title</b>", frame, ("note & <i>rule</i>",),
                  {"paper": ".4g", "ours": ".4g", "difference": ".4g"})
    base = {"experiment": "x<y", "title": "T \"&\" <t>", "factor": "f", "tables": (table,),
            "figures": (), "records_used": 3, "records_expected": 4, "records_missing": 1}
    return ReportInputs(**{**base, **kw})


def test_every_value_is_escaped_and_large_differences_are_marked():
    frame = pd.DataFrame({"item": ["<script>alert(1)</script>", "b", "c"],
                          "paper": [70.0, 48.0, 1.0], "ours": [122.0, 46.0, float("nan")],
                          "difference": [52.0, -2.0, float("nan")]})
    page = render_report(_inputs(frame, validation_errors=("bad <part> file",),
                                 records=pd.DataFrame({"host": ["<h>"], "wall_time_s": [90.0]})))
    assert "<script" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "a &lt;b&gt;title&lt;/b&gt;" in page and "note &amp; &lt;i&gt;rule&lt;/i&gt;" in page
    assert "bad &lt;part&gt; file" in page and 'class="problems"' in page
    assert "&lt;h&gt; (1 records)" in page and "1 min 30 s over 1 runs" in page
    assert "3 used, 4 expected, 1 missing" in page
    assert page.count('class="num large"') == 2 and page.count('class="num missing"') == 2
    _self_contained(page)


@pytest.mark.parametrize(("paper", "ours", "mark"), [
    (70, 122, "large"), (96, 123, ""), (48, 46, ""), (0, 0, ""), (0, 1, "large"),
    (-52, -190, "large"), (17, -106, "large"), (5, float("nan"), "missing"), (float("nan"), 3, "")])
def test_the_large_difference_rule(paper, ours, mark):
    assert row_mark(paper, ours) == mark


def test_paper_runs_each_campaign_and_links_its_report(tmp_path, capsys):
    """`mira paper` on two small campaigns: run, validate, analyse, report, one index."""
    results = tmp_path / "results"
    code, out, _ = run(["paper", "--experiments", "smoke,smoke-exp8", "--no-memory",
                        "--experiments-dir", REPO / "experiments", "--manifests-dir",
                        REPO / "manifests", "--results-dir", results], capsys)
    assert code == 0 and "2 campaigns in" in out, out
    index = (results / "index.html").read_text()
    for name in ("smoke", "smoke-exp8"):
        assert f'href="{name}/report.html"' in index
        assert (results / name / "report.html").stat().st_size > 0
    assert out.count("clean") == 2
