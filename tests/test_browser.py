"""The scene explorer in a real browser: JupyterLab on a free 127.0.0.1 port opens
notebooks/07_scene_explorer.py as `make lab` does (jupytext, the settings override), runs it
with its defaults against a results root laid out as after training (tiny GAVA and GAVA (-VM)
runs), and headless Chromium checks that the slider and the interactive (plotly) figure
rendered, with its time slider, its frames and the neighbours' hover text, that stepping, the
5% worst filter and the two runs side by side answer, and that no cell reported an error.

Needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them); skipped, with
the reason, only where they are absent. ``GAVA_LAB_SCREENSHOT=<path>`` also saves the page on
the 5% worst scenes of the train split, and ``GAVA_LAB_EXPLORER_LOGS=<results root>`` serves
those runs instead of the tiny ones (how ``docs/figures/scene_explorer.png`` was made: see
docs/notebooks.md)."""

import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.browser]

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition, timeout: float, what: str, interval: float = 0.5):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


@pytest.fixture()
def lab(tmp_path, request):
    """A checkout-like folder (notebooks/07, logs/ -> the tiny runs) served by JupyterLab."""
    logs = os.environ.get("GAVA_LAB_EXPLORER_LOGS") or request.getfixturevalue("tiny_gava_pair")
    notebooks = tmp_path / "checkout" / "notebooks"
    notebooks.mkdir(parents=True)
    shutil.copy(ROOT / "notebooks" / "07_scene_explorer.py", notebooks)
    (tmp_path / "checkout" / "logs").symlink_to(Path(logs).resolve(), target_is_directory=True)
    settings = tmp_path / "settings"
    settings.mkdir()
    overrides = json.loads((ROOT / "notebooks" / ".jupyterlab-overrides.json").read_text())  # as `make lab`
    overrides["@jupyterlab/apputils-extension:notification"] = {"checkForUpdates": False, "fetchNews": "false"}
    (settings / "overrides.json").write_text(json.dumps(overrides))
    port, token = free_port(), secrets.token_hex(16)
    env = {**os.environ, "JUPYTER_CONFIG_DIR": str(tmp_path / "config"), "JUPYTER_RUNTIME_DIR": str(tmp_path / "run"),
           "OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}",
               "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={notebooks}",
               f"--LabApp.app_settings_dir={settings}", "--LabApp.expose_app_in_browser=True"]
    if os.geteuid() == 0:
        command.append("--allow-root")
    log = open(tmp_path / "lab.log", "w")
    server = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)

    def ready():
        if server.poll() is not None:
            raise AssertionError(f"JupyterLab exited: {(tmp_path / 'lab.log').read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status?token={token}", timeout=2) as r:
                return r.status == 200
        except OSError:
            return False

    try:
        wait_for(ready, 90, "JupyterLab to answer")
        yield f"http://127.0.0.1:{port}", token, tmp_path / "checkout"
    finally:
        server.terminate()
        try:
            server.wait(20)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()


@pytest.fixture()
def browser():
    if not (CHROMIUM and DRIVER):
        pytest.skip("chromium and chromedriver are not installed (apt-get install -y chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1500,1500"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()


CELL_ERRORS = """
const panel = window.jupyterapp.shell.currentWidget;
const errors = [];
for (const cell of panel.content.model.cells) {
  if (cell.type !== 'code') continue;
  for (const output of cell.outputs.toJSON()) {
    if (output.output_type === 'error') errors.push(output.ename + ': ' + output.evalue);
  }
}
return errors;
"""


# the plotly figure in the explorer's output widget, as plotly.js holds it (null before it is drawn)
PLOTLY_FIGURE = """
const plot = document.querySelector('.widget-output .js-plotly-plot');
if (!plot || !plot.data || !plot._transitionData) return null;
const runs = [...new Set(plot.data.filter(t => t.meta && t.meta.run).map(t => t.meta.run))].sort();
const neighbours = plot.data.find(t => t.meta && t.meta.part === 'neighbours');
return {title: plot.layout.title.text, frames: plot._transitionData._frames.length, runs: runs,
        sliders: plot.querySelectorAll('.slider-container').length, hover: neighbours ? neighbours.text : []};
"""


def click_button(driver, text: str) -> None:
    from selenium.webdriver.common.by import By

    (button,) = [b for b in driver.find_elements(By.CSS_SELECTOR, "button.jupyter-widgets") if b.text.strip() == text]
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", button)
    button.click()


def test_explorer_runs_in_jupyterlab(browser, lab, tmp_path):
    try:
        drive_the_explorer(lab, browser)
    except BaseException:
        browser.save_screenshot(str(tmp_path / "page.png"))  # what the page showed when it failed
        (tmp_path / "page.html").write_text(browser.page_source)
        raise


def drive_the_explorer(lab, browser):
    from selenium.webdriver.common.by import By

    url, token, checkout = lab
    browser.get(f"{url}/lab/tree/07_scene_explorer.py?token={token}")
    wait_for(lambda: browser.execute_script(
        "const w = window.jupyterapp && window.jupyterapp.shell.currentWidget;"
        "return !!(w && w.content && w.content.model && w.sessionContext && w.sessionContext.session"
        " && w.sessionContext.session.kernel && w.sessionContext.session.kernel.status === 'idle');"),
        120, "the notebook (jupytext) with an idle kernel")
    browser.execute_script("window.jupyterapp.commands.execute('notebook:run-all-cells');")
    manifest = checkout / "outputs" / "notebooks" / "07_scene_explorer_manifest.json"
    wait_for(manifest.is_file, 240, "the notebook to run to its last cell")
    assert json.loads(manifest.read_text())["missing"] == []  # run A and run B were found with no edits

    def status() -> str:
        found = browser.find_elements(By.CSS_SELECTOR, ".widget-html-content")
        return " ".join(e.text for e in found)

    def scene_number() -> int | None:
        found = re.search(r"scene (\d+) of \d+ selected", status())
        return int(found.group(1)) if found else None

    wait_for(lambda: scene_number() is not None, 60, "the explorer's status line")
    opened = scene_number()  # run A's worst scene with neighbours, wherever it sits in the pool
    assert browser.find_elements(By.CSS_SELECTOR, ".widget-slider")
    wait_for(lambda: browser.execute_script(PLOTLY_FIGURE), 60, "the plotly figure in the output widget")
    drawn = browser.execute_script(PLOTLY_FIGURE)
    assert drawn["sliders"] == 1 and drawn["frames"] == 41  # the time slider: 3 s history + 5 s future at 5 Hz
    # A and B, each labelled with where it comes from
    assert [run.split(", seed 1")[0] for run in drawn["runs"]] == ["GAVA (-VM) (table2_no_vm", "GAVA (table1_gava"]
    assert drawn["hover"] and all("speed" in text and "attention" in text for text in drawn["hover"])
    assert "GAVA (table1_gava, seed 1" in status() and "GAVA (-VM) (table2_no_vm, seed 1" in status()
    first = drawn["title"]

    click_button(browser, "next ▶")
    wait_for(lambda: scene_number() == opened + 1, 30, "the next scene")
    wait_for(lambda: (browser.execute_script(PLOTLY_FIGURE) or {}).get("title") not in (None, first), 30,
             "a redrawn figure")
    click_button(browser, "5% worst of A")
    wait_for(lambda: "worst first, top 5%" in status() and "scene 1 of" in status(), 30, "the 5% worst scenes")
    click_button(browser, "5% largest A-B gap")
    wait_for(lambda: "largest difference, top 5%" in status(), 30, "the largest A-B gaps")
    assert browser.execute_script(CELL_ERRORS) == []

    target = os.environ.get("GAVA_LAB_SCREENSHOT")
    if target:
        from selenium.webdriver.support.ui import Select

        split = next(e for e in browser.find_elements(By.CSS_SELECTOR, ".widget-dropdown")
                     if e.text.startswith("split"))
        Select(split.find_element(By.TAG_NAME, "select")).select_by_visible_text("train")
        wait_for(lambda: "train sample" in status(), 60, "the train split")
        click_button(browser, "5% worst of A")
        wait_for(lambda: "worst first" in status() and "train sample" in status(), 30, "the worst train scenes")
        box = browser.find_element(By.CSS_SELECTOR, ".widget-vbox")
        browser.execute_script("arguments[0].scrollIntoView({block: 'start'});", box)
        time.sleep(1)
        browser.save_screenshot(str(Path(target).resolve()))
