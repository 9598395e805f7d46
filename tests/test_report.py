"""The report folder of ``fuzzypdc run``: results.json against its schema, report.html in a browser.

The study runs once per module on a small configuration (one controller, coarse step, no
animation).  The page is opened in real headless chromium driven over the DevTools protocol on a
pipe (``--remote-debugging-pipe``: file descriptors 3 and 4, messages separated by NUL bytes), so
no port, no websocket client and no browser library are needed.  CI installs chromium; when it is
missing, the test installs Debian's chromium itself when it runs as root with apt-get (a fresh
machine of CI's kind), and otherwise skips with the reason (it fails instead under CI).
"""

from __future__ import annotations

import ast
import base64
import fcntl
import html
import json
import os
import re
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import fuzzypdc
from fuzzypdc.cli import main
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.report.schema import load_schema, validate_results
from fuzzypdc.report.sections.checks import poles_title

#: A study small enough to run in seconds; every table that costs time is cut down.
SMALL_CONFIG = """\
[controllers]
names = ["classical"]

[simulation]
dt = 0.002

[robustness]
n_paths = 2
n_errors = 1

[type2]
n_grid = 2

[report]
animation = false
"""

#: Seconds allowed for chromium to start, load the page and answer.
BROWSER_TIMEOUT = 60.0
#: A study on a path and from a start the paper never had: the report must say so.
CUSTOM_CONFIG = """\
[path]
control_points = [[0.0, 0.0], [0.5, 0.4], [1.0, 0.4], [1.5, 0.0]]

[simulation]
dt = 0.002
e0 = [0.05, -0.02]
e0_theta_deg = 3.0

[controllers]
names = ["classical", "type1"]

[comparison]
scenarios = []

[report]
animation = false
"""

#: Browser window of the screenshot [px]: the report's tables must fit a 1400 px page.
WINDOW = (1400, 2000)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(*argv) -> int:
    return main(["run", *map(str, argv)])


@pytest.fixture(scope="module")
def small_config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("config") / "small.toml"
    path.write_text(SMALL_CONFIG, encoding="utf-8")
    return path


#: The study of `report`, as ``fuzzypdc run`` computed it (`_SmallStudy.result`).
class _SmallStudy:
    result = None


@pytest.fixture(scope="module")
def report(tmp_path_factory, small_config) -> Path:
    import fuzzypdc.report.study as report_study

    compute = report_study.compute_study

    def recorded(*args, **kwargs):
        _SmallStudy.result = compute(*args, **kwargs)
        return _SmallStudy.result

    out = tmp_path_factory.mktemp("study") / "report"
    with pytest.MonkeyPatch.context() as m:
        m.setattr(report_study, "compute_study", recorded)
        assert _run("--config", small_config, "--out", out, "--quiet") == 0
    return out


@pytest.fixture(scope="module")
def custom_report(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("custom")
    config = root / "custom.toml"
    config.write_text(CUSTOM_CONFIG, encoding="utf-8")
    assert _run("--config", config, "--out", root / "report", "--quiet") == 0
    return root / "report"


# ------------------------------------------------------------------------- results.json


def test_results_json_follows_the_shipped_schema(report):
    results = json.loads((report / "results.json").read_text(encoding="utf-8"))
    validate_results(results)
    assert set(results["controllers"]) == {"classical"}


def test_schema_documents_every_declared_field():
    def walk(node, where):
        if isinstance(node, dict):
            for name, sub in node.get("properties", {}).items():
                assert "description" in sub, f"{where}.{name} has no description"
            for key, sub in node.items():
                walk(sub, f"{where}.{key}")
        elif isinstance(node, list):
            for k, sub in enumerate(node):
                walk(sub, f"{where}[{k}]")

    schema = load_schema()
    assert schema["$schema"].endswith("2020-12/schema")
    walk(schema, "$")


def test_broken_results_name_the_json_path(report):
    results = json.loads((report / "results.json").read_text(encoding="utf-8"))
    del results["reference"]["v_R_max"]
    with pytest.raises(InvalidInputError, match=r"\$\.reference: 'v_R_max' is a required"):
        validate_results(results)


def test_declared_fields_are_type_checked(report):
    results = json.loads((report / "results.json").read_text(encoding="utf-8"))
    results["controllers"]["classical"]["metrics"]["max_abs_error"]["e_y"] = "large"
    with pytest.raises(InvalidInputError, match=r"\$\.controllers\.classical\.metrics"):
        validate_results(results)
    results = json.loads((report / "results.json").read_text(encoding="utf-8"))
    results["designs"]["type1"] = {
        "certified": True,
        "condition": "tanaka-wang",
        "premise_bounds": [[-1.0, 1.0], [0.5]],
        "P": [[1.0]],
        "F": [[[1.0]]],
        "decay_rate": None,
    }
    with pytest.raises(InvalidInputError, match=r"\$\.designs\.type1\.premise_bounds\[1\]"):
        validate_results(results)


def test_extra_blocks_are_allowed(report):
    results = json.loads((report / "results.json").read_text(encoding="utf-8"))
    results["robustness"] = {"anything": [1, 2, 3]}
    validate_results(results)


def test_verdicts_of_results_json_are_the_report_s(report):
    results = json.loads((report / "results.json").read_text(encoding="utf-8"))
    page = (report / "report.html").read_text(encoding="utf-8")
    claim = results["checks"]["claim"]
    assert f'<p class="verdict">{claim["text"]}</p>' in page
    assert claim["text"].startswith("Not enough controllers")  # only the classical one ran
    assert "robustness" not in results  # type2 is not configured


# ---------------------------------------------------------- the report follows the configuration


def _page(folder: Path) -> str:
    return (folder / "report.html").read_text(encoding="utf-8")


def _headings(page: str) -> list:
    return [html.unescape(h) for h in re.findall(r"<h2>(.*?)</h2>", page)]


def _headers(page: str) -> list:
    cells = re.findall(r"<th>(.*?)</th>", page)
    return [html.unescape(re.sub(r"<[^>]+>", "", h)) for h in cells]


def test_a_configured_path_and_start_are_what_the_report_shows(custom_report):
    page = _page(custom_report)
    heads = _headings(page)
    assert "Tracking from e0 = (0.05 m, -0.02 m, 3 deg)" in heads, heads
    assert not any("paper's initial error" in h for h in heads), heads
    assert "Checked against the paper" not in heads, "paper checks shown for another path"
    assert "The paper's claim on this configuration" in heads, heads
    assert "are not compared here" in html.unescape(page)
    assert "The paper's Bezier paths (a)-(d)" not in html.unescape(page)
    assert "The configured path, a Bezier curve of degree 3" in page
    # only type-1 ran: its pole figure says so, and does not overwrite the type-1 section's
    names = {p.name for p in custom_report.iterdir()}
    assert {"poles_type1.png", "poles_checks_type1.png"} <= names
    assert "poles_type1_type2.png" not in names
    assert "of the type-1 tracking design." in page and "type-2 design (on" not in page
    results = json.loads((custom_report / "results.json").read_text(encoding="utf-8"))
    validate_results(results)


def test_the_paper_s_path_and_start_keep_the_paper_s_checks(report):
    page = html.unescape(_page(report))
    heads = _headings(page)
    assert "Tracking from the paper's initial error" in heads, heads
    assert "Checked against the paper" in heads, heads
    assert "this run studies path (a)" in page
    assert "Reference extremes: the paper's sampled values" in page


def test_pole_figure_titles_name_the_designs_that_ran():
    assert poles_title(["type1"]) == "location of the closed-loop poles, type-1"
    assert poles_title(["type2"]) == "location of the closed-loop poles, type-2"
    assert poles_title(["type1", "type2"]).endswith("type-1 and type-2")


def test_study_context_tells_the_paper_s_configuration_from_others():
    from fuzzypdc.report.sections.context import study_context
    from fuzzypdc.study.config import DEFAULT_CONFIG, merge_config
    from fuzzypdc.study.setup import study_setup

    def ctx(override):
        config = merge_config(DEFAULT_CONFIG, override, source="test")
        return study_context(config, study_setup(config))

    paper = ctx({})
    assert paper.paper_numbers_apply and paper.paper_start and paper.paper_label == "a"
    assert paper.start_name == "the paper's initial error"
    assert not ctx({"path": {"label": "b"}}).paper_numbers_apply
    assert not ctx({"time_law": {"duration": 2.0}}).paper_numbers_apply
    mine = ctx({"path": {"control_points": [[0, 0], [1, 1]]}, "simulation": {"e0": [0.1, 0]}})
    assert not mine.paper_numbers_apply and not mine.paper_start and mine.degree == 1
    assert mine.start_name == "e0 = (0.1 m, 0 m, -6 deg)"
    assert mine.path_name == "the configured path (Bezier curve of degree 1)"


def test_metric_headers_carry_units_and_no_snake_case(report, custom_report):
    for folder in (report, custom_report):
        headers = _headers(_page(folder))
        snake = [h for h in headers if re.fullmatch(r"[a-z0-9]+(_[a-z0-9]+)+", h)]
        assert not snake, f"snake_case headers in {folder.name}: {snake}"
        assert "ISE [m^2 s]" in headers and "effort [m^2/s]" in headers, headers
        assert '<th>ISE <span class="u">[m^2 s]</span></th>' in _page(folder)  # unit kept whole
    metrics = (custom_report / "metrics.csv").read_text(encoding="utf-8").splitlines()[0]
    columns = metrics.split(",")
    assert columns[0] == "controller"
    assert all(re.search(r"\[[^\]]+\]$", c) for c in columns[1:]), columns


def test_every_reported_metric_has_a_label_with_a_unit():
    from fuzzypdc.report.plots.labels import METRIC_LABELS, metric_label
    from fuzzypdc.study.compare import RANKED_METRICS, TABLE_METRICS
    from fuzzypdc.study.robustness import STUDY_METRICS

    for key in (*TABLE_METRICS, *RANKED_METRICS, *STUDY_METRICS):
        assert key in METRIC_LABELS, f"{key} has no label"
        assert metric_label(key).endswith("]"), metric_label(key)
    assert metric_label("ise") == "ISE [m^2 s]"


# ------------------------------------------------------------------------- layering

#: Packages the study layer must not import (it computes; the report renders).
FORBIDDEN_IN_STUDY = ("fuzzypdc.report", "fuzzypdc.cli", "matplotlib")


def _imported_modules(path: Path) -> set:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_figures_leave_the_user_s_matplotlib_backend_alone(tmp_path):
    code = (
        "import sys, matplotlib; matplotlib.use('pdf'); import fuzzypdc.report.plots as plots; "
        "from fuzzypdc.robot.paths import paper_path; "
        "plots.save_figure(plots.plot_paths({'a': paper_path('a')}), sys.argv[1], "
        "formats=('png',)); print(matplotlib.get_backend())"
    )
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "paths")],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "pdf", "drawing a figure switched the user's backend"
    assert (tmp_path / "paths.png").read_bytes().startswith(PNG_MAGIC)


def test_study_modules_import_neither_report_nor_matplotlib():
    study = Path(fuzzypdc.__file__).parent / "study"
    files = sorted(study.glob("*.py"))
    assert len(files) > 5, f"found only {files} in {study}"
    bad = {
        f.name: sorted(m for m in _imported_modules(f) if m.startswith(FORBIDDEN_IN_STUDY))
        for f in files
    }
    bad = {k: v for k, v in bad.items() if v}
    assert not bad, f"fuzzypdc.study imports the report layer or matplotlib: {bad}"


def test_computing_the_study_loads_no_report_code():
    """At run time too (an indirect import through another package counts)."""
    code = (
        "import sys\n"
        "import fuzzypdc.study.runner, fuzzypdc.study.setup, fuzzypdc.study.robustness\n"
        f"print([m for m in sys.modules if m.startswith({FORBIDDEN_IN_STUDY!r})])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    assert out.strip() == "[]", out


# ------------------------------------------------------------------------- report folder


def test_existing_report_is_kept_without_force(report, small_config, tmp_path, capsys):
    out = tmp_path / "report"
    shutil.copytree(report, out)
    before = (out / "results.json").read_bytes()
    (out / "mine.txt").write_text("a user's note", encoding="utf-8")
    assert _run("--config", small_config, "--out", out, "--quiet") == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "mine.txt").exists()
    assert (out / "results.json").read_bytes() == before


def test_force_replaces_only_after_success(report, small_config, tmp_path, capsys, monkeypatch):
    out = tmp_path / "report"
    shutil.copytree(report, out)
    (out / "mine.txt").write_text("a user's note", encoding="utf-8")
    # A negative step passes the config reader and fails inside the study, after the reference
    # section has already written its figures into the temporary folder.
    failing = tmp_path / "failing.toml"
    failing.write_text(SMALL_CONFIG.replace("dt = 0.002", "dt = -0.002"), encoding="utf-8")
    assert _run("--config", failing, "--out", out, "--quiet", "--force") == 2
    assert "dt" in capsys.readouterr().err
    assert (out / "mine.txt").exists(), "a failed --force run must leave the old report intact"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["failing.toml", "report"], (
        "a failed run left its temporary folder behind"
    )
    # The successful run renders the study of `report` (the same configuration) instead of
    # computing it again: what is checked here is the folder, written and swapped in.
    import fuzzypdc.report.study as report_study

    def computed(config, *args, **kwargs):
        assert config == _SmallStudy.result.config
        return _SmallStudy.result

    monkeypatch.setattr(report_study, "compute_study", computed)
    assert _run("--config", small_config, "--out", out, "--quiet", "--force") == 0
    assert not (out / "mine.txt").exists()
    validate_results(json.loads((out / "results.json").read_text(encoding="utf-8")))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["failing.toml", "report"]


# ------------------------------------------------------------------------- the browser


#: Names a Chromium-family browser goes by on PATH.
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
#: Seconds allowed for ``apt-get update`` plus ``apt-get install chromium``.
INSTALL_TIMEOUT = 900.0
_installed: dict = {}


def _find_browser() -> str | None:
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    return None


def _browser_required() -> bool:
    """CI must run the browser test: there a missing browser fails instead of skipping."""
    return bool(os.environ.get("FUZZYPDC_REQUIRE_BROWSER") or os.environ.get("CI"))


def _install_chromium() -> str:
    """Install Debian's chromium with apt-get (root only); return what was tried and said."""
    if "log" in _installed:  # once per session, whatever the outcome
        return _installed["log"]
    log = []
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (
        ["apt-get", "update", "-qq"],
        ["apt-get", "install", "-y", "-qq", "-o", "DPkg::Lock::Timeout=300", "chromium"],
    ):
        try:
            done = subprocess.run(
                cmd, env=env, capture_output=True, text=True, timeout=INSTALL_TIMEOUT
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            log.append(f"{' '.join(cmd)}: {exc}")
            break
        if done.returncode != 0:
            log.append(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()[-500:]}")
            break
    _installed["log"] = "; ".join(log)
    return _installed["log"]


def _chromium() -> str:
    """A headless-capable browser: found on PATH, or installed with apt-get when root.

    Without one (not root, no apt-get, or the install failed) the test is skipped with the
    reason, except under CI (``CI`` or ``FUZZYPDC_REQUIRE_BROWSER`` set), where it fails.
    """
    found = _find_browser()
    if found:
        return found
    can_install = hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get")
    why = "no chromium on PATH (looked for " + ", ".join(BROWSERS) + ")"
    if can_install:
        log = _install_chromium()
        found = _find_browser()
        if found:
            return found
        why += f"; apt-get install chromium failed: {log or 'no browser on PATH afterwards'}"
    else:
        why += "; not root with apt-get, so the test cannot install it"
    why += "; install it (Debian: apt-get install chromium) to run the browser test"
    if _browser_required():
        pytest.fail(why)
    pytest.skip(why)


def _above_10(fd: int) -> int:
    """``fd`` moved to a descriptor >= 10 (close-on-exec, like the one it replaces)."""
    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return high


class DevTools:
    """A minimal Chrome DevTools Protocol client over ``--remote-debugging-pipe``."""

    def __init__(self, binary: str, user_data_dir: Path):
        # every pipe end above fd 10: the child's dup2 onto 3 and 4 must not hit one of them
        # (with few files open, as under ``pytest -s``, os.pipe() returns 3 and 4 themselves)
        to_child_r, self._to_child = map(_above_10, os.pipe())
        self._from_child, from_child_w = map(_above_10, os.pipe())

        def wire_fds():  # runs in the child: it reads commands on fd 3, writes answers on fd 4
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        args = [
            binary,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--remote-debugging-pipe",
            f"--user-data-dir={user_data_dir}",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            args,
            preexec_fn=wire_fds,
            # dup2 leaves fds 3 and 4 inheritable; close_fds would close them again before exec
            # (the pipes' own descriptors are non-inheritable, PEP 446, so nothing else leaks)
            close_fds=False,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []

    def close(self) -> str:
        """Stop the browser; return its stderr (for failure messages)."""
        for fd in (self._to_child, self._from_child):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            _, err = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        return err.decode("utf-8", "replace")[-3000:]

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._from_child], [], [], left)
            if ready:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise ConnectionError("chromium closed the DevTools pipe (did it crash?)")
                self._buffer += chunk
        raw, _, self._buffer = self._buffer.partition(b"\0")
        return json.loads(raw)

    def send(self, method: str, params: dict | None = None, *, session: str | None = None):
        """Send a command and wait for its answer; events seen meanwhile go to ``events``."""
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session is not None:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + BROWSER_TIMEOUT
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"DevTools {method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, method: str, *, session: str):
        """Wait for an event (it may already have arrived)."""
        deadline = time.monotonic() + BROWSER_TIMEOUT
        while True:
            for ev in self.events:
                if ev.get("method") == method and ev.get("sessionId") == session:
                    return ev
            self.events.append(self._read_message(deadline))


#: Runs in the page: wait until every image is decoded (or failed), then describe them.
_IMAGES_JS = """
(async () => {
  const imgs = Array.from(document.images);
  await Promise.all(imgs.map(i => i.decode().catch(() => null)));
  return imgs.map(i => ({alt: i.alt.slice(0, 80), complete: i.complete,
                         width: i.naturalWidth, height: i.naturalHeight}));
})()
"""


#: Runs in the page: where every table ends, and whether it sits in a horizontally scrolling box.
_TABLES_JS = """
(() => {
  const tables = Array.from(document.querySelectorAll('table')).map(t => {
    let el = t.parentElement, scroller = null;
    while (el && el !== document.body) {
      const ox = getComputedStyle(el).overflowX;
      if (ox === 'auto' || ox === 'scroll') { scroller = el; break; }
      el = el.parentElement;
    }
    return {caption: (t.caption ? t.caption.textContent : '').slice(0, 80),
            right: t.getBoundingClientRect().right, scrollWidth: t.scrollWidth,
            scrollerRight: scroller ? scroller.getBoundingClientRect().right : null};
  });
  return {viewport: document.documentElement.clientWidth,
          pageWidth: document.documentElement.scrollWidth, tables};
})()
"""


def _layout_problems(layout: dict) -> list[str]:
    """Tables wider than the window outside a scrolling box, and a page wider than the window."""
    vw = layout["viewport"]
    out = []
    if layout["pageWidth"] > vw:
        out.append(f"the page is {layout['pageWidth']} px wide in a {vw} px window")
    for tb in layout["tables"]:
        fits = tb["right"] <= vw + 0.5
        scrolls = tb["scrollerRight"] is not None and tb["scrollerRight"] <= vw + 0.5
        if not (fits or scrolls):
            out.append(f"table {tb['caption']!r} ends at {tb['right']:.0f} px (window {vw} px)")
    return out


def _page_problems(events: list[dict]) -> list[str]:
    out = []
    for ev in events:
        method, p = ev.get("method"), ev.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append("console." + p["type"] + ": " + str(p.get("args")))
        elif method == "Runtime.exceptionThrown":
            out.append("exception: " + str(p.get("exceptionDetails", {}).get("text")))
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            entry = p["entry"]
            out.append(f"log: {entry.get('text')} ({entry.get('url', '')})")
    return out


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """One headless chromium for the module's pages (`inspect_page` opens each in a new tab)."""
    devtools = DevTools(_chromium(), tmp_path_factory.mktemp("chromium-profile"))
    yield devtools
    devtools.close()


def inspect_page(html_file: Path, browser: DevTools) -> dict:
    """Open ``html_file`` in a new tab of ``browser``; return its images, the errors that tab
    logged and a PNG."""
    try:
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        attached = browser.send("Target.attachToTarget", {"targetId": target, "flatten": True})
        session = attached["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            browser.send(f"{domain}.enable", session=session)
        browser.send(
            "Emulation.setDeviceMetricsOverride",
            {"width": WINDOW[0], "height": WINDOW[1], "deviceScaleFactor": 1, "mobile": False},
            session=session,
        )
        url = html_file.resolve().as_uri()
        nav = browser.send("Page.navigate", {"url": url}, session=session)
        if "errorText" in nav:
            pytest.fail(f"chromium could not open {url}: {nav['errorText']}")
        browser.wait_event("Page.loadEventFired", session=session)

        def evaluate(expression):
            params = {"expression": expression, "awaitPromise": True, "returnByValue": True}
            return browser.send("Runtime.evaluate", params, session=session)["result"]["value"]

        page = {
            "images": evaluate(_IMAGES_JS),
            "title": evaluate("document.title"),
            "layout": evaluate(_TABLES_JS),
        }
        page["png"] = base64.b64decode(
            browser.send(
                "Page.captureScreenshot",
                {"format": "png", "captureBeyondViewport": True},
                session=session,
            )["data"]
        )
        page["problems"] = _page_problems(
            [ev for ev in browser.events if ev.get("sessionId") == session]
        )
        browser.send("Target.closeTarget", {"targetId": target})
        return page
    except (TimeoutError, ConnectionError, RuntimeError) as exc:
        pytest.fail(f"driving chromium failed: {exc}\nchromium stderr:\n{browser.close()}")


def _check_page(page: dict) -> None:
    assert page["title"], "report.html has no <title>"
    images = page["images"]
    assert images, "report.html shows no figures"
    broken = [im for im in images if not (im["complete"] and im["width"] > 0)]
    assert not broken, f"{len(broken)} of {len(images)} images did not load: {broken}"
    assert not page["problems"], "the page logged errors:\n" + "\n".join(page["problems"])
    assert page["layout"]["tables"], "report.html shows no tables"
    problems = _layout_problems(page["layout"])
    assert not problems, f"at {WINDOW[0]} px: " + "; ".join(problems)
    assert page["png"].startswith(PNG_MAGIC) and len(page["png"]) > 10_000, "not a PNG"


def test_report_opens_in_chromium(report, browser):
    _check_page(inspect_page(report / "report.html", browser))


def test_report_of_a_configured_path_opens_and_fits_in_chromium(custom_report, browser):
    _check_page(inspect_page(custom_report / "report.html", browser))


def test_browser_check_sees_broken_images_and_errors(tmp_path, browser):
    """The harness itself: a page with a missing image and a console error is caught."""
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<!doctype html><html><head><title>bad</title></head><body>"
        '<img alt="missing" src="no-such-figure.png">'
        "<script>console.error('boom')</script></body></html>",
        encoding="utf-8",
    )
    page = inspect_page(bad, browser)
    assert [im["width"] for im in page["images"]] == [0]
    assert any("boom" in p for p in page["problems"]), page["problems"]
    assert page["png"].startswith(PNG_MAGIC)


def test_browser_check_sees_a_table_wider_than_the_page(tmp_path, browser):
    """The harness: a 3000 px table overflows unless it sits in a scrolling box."""
    cells = "".join(f"<td>{'x' * 40}</td>" for _ in range(12))
    wide = f"<table style='width:3000px'><caption>wide</caption><tr>{cells}</tr></table>"
    page_file = tmp_path / "wide.html"
    page_file.write_text(f"<!doctype html><title>w</title><body>{wide}</body>", encoding="utf-8")
    problems = _layout_problems(inspect_page(page_file, browser)["layout"])
    assert any("'wide'" in p for p in problems) and any("page is" in p for p in problems)
    scrolled = tmp_path / "scrolled.html"  # another file: no cached copy of the first
    scrolled.write_text(
        f"<!doctype html><title>w</title><body><div style='overflow-x:auto'>{wide}</div></body>",
        encoding="utf-8",
    )
    assert _layout_problems(inspect_page(scrolled, browser)["layout"]) == []


def test_a_missing_browser_is_installed_or_skipped_with_the_reason(monkeypatch):
    """No browser on PATH: not root -> skipped (failed under CI); root -> apt-get is tried."""
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.delenv("CI", raising=False)
    monkeypatch.delenv("FUZZYPDC_REQUIRE_BROWSER", raising=False)
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    with pytest.raises(pytest.skip.Exception, match="apt-get install chromium"):
        _chromium()
    monkeypatch.setenv("CI", "1")
    with pytest.raises(pytest.fail.Exception, match="not root with apt-get"):
        _chromium()
    monkeypatch.delenv("CI")
    tried = []
    monkeypatch.setattr(os, "geteuid", lambda: 0)
    monkeypatch.setattr(
        shutil, "which", lambda name: "/usr/bin/apt-get" if name == "apt-get" else None
    )
    monkeypatch.setattr(
        sys.modules[__name__], "_install_chromium", lambda: tried.append(1) or "E: no net"
    )
    with pytest.raises(pytest.skip.Exception, match="E: no net"):
        _chromium()
    assert tried == [1]
