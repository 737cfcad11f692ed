"""The viewer page in a real headless Chromium (Debian's ``chromium`` + ``chromium-driver``).

A live ``afford serve`` on a loopback port extracts a small generated scene; the page must load
it, draw its points and show its affordance tags, and a click on a tag must show that
primitive's explanation. A screenshot is written as a test artefact to
``$AFFORD_TEST_ARTIFACTS`` (default ``build/test-artifacts``). Without a browser the test
skips, except under ``CI=true``, where the project's scripts install one
(``scripts/services.sh``) and its absence is a failure.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
ARTIFACTS = Path(os.environ.get("AFFORD_TEST_ARTIFACTS", ROOT / "build" / "test-artifacts"))

pytestmark = pytest.mark.slow


def _need_browser() -> None:
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    if missing:
        message = (
            f"no headless browser: {', '.join(missing)} missing (Debian: chromium chromium-driver)"
        )
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    pytest.importorskip("selenium", reason="selenium is in the test extra")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory):
    """``afford serve`` on 127.0.0.1 with one extracted scene: (base URL, token, scene id)."""
    import httpx2 as httpx
    from afford.geometry.synthetic import make_scene, save_scene

    tmp = tmp_path_factory.mktemp("viewer")
    token = "viewer-test-token"
    (tmp / "token").write_text(token + "\n")
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "afford", "serve", "--port", str(port),
         "--db", f"sqlite:///{tmp / 'afford.db'}", "--data", str(tmp / "data"),
         "--token-file", str(tmp / "token"), "--rules", str(ROOT / "rules" / "table1.aff")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    try:
        client = httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"})
        for _ in range(200):
            try:
                if client.get("/v1/health").status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.1)
        else:
            pytest.fail(
                "afford serve did not start: " + (proc.stderr.read() if proc.stderr else "")
            )
        folder = tmp / "scene"
        save_scene(make_scene("obstacle", n_views=2, width=240, height=180, seed=0), folder)
        archive = tmp / "obstacle.zip"
        with zipfile.ZipFile(archive, "w") as zf:
            for path in sorted(folder.rglob("*")):
                zf.write(path, path.relative_to(folder))
        with archive.open("rb") as fh:
            answer = client.post(
                "/v1/scenes", files={"file": ("obstacle.zip", fh, "application/zip")}
            )
        assert answer.status_code == 202, answer.text
        scene_id, job = answer.json()["id"], answer.json()["job"]
        for _ in range(600):
            state = client.get(f"/v1/jobs/{job}").json()
            if state["state"] in ("done", "failed"):
                break
            time.sleep(0.2)
        assert state["state"] == "done", state
        yield base, token, scene_id
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_viewer_shows_points_and_tags_in_chromium(live_server) -> None:
    _need_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    base, token, scene_id = live_server
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--window-size=1200,800"):  # fmt: skip
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    try:
        driver.get(f"{base}/")  # reads need the token: the page takes it from its field
        driver.find_element(By.ID, "token").send_keys(token)
        driver.execute_script("document.getElementById('token').dispatchEvent(new Event('change'))")
        wait = WebDriverWait(driver, 60)
        wait.until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-loaded"))
        assert driver.find_element(By.TAG_NAME, "body").get_attribute("data-loaded") == str(
            scene_id
        )
        status = driver.find_element(By.ID, "status").text
        assert "points shown" in status, status
        tags = [t.text for t in driver.find_elements(By.CSS_SELECTOR, "#tags .tag span")]
        assert "Support" in tags and "Lean" in tags, tags  # the floor and the wall
        drawn = driver.execute_script(
            "const c = document.getElementById('points');"
            "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
            "let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] < 250 || d[i+1] < 250) n++;"
            "return n;"
        )
        assert drawn > 5000, f"only {drawn} pixels drawn"
        driver.find_element(By.CSS_SELECTOR, "#tags .tag").click()
        wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, "#detail-body table"))
        details = driver.find_element(By.ID, "detail-body").text
        assert "confidence" in details and "margin" in details, details
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(ARTIFACTS / "viewer.png"))
    finally:
        driver.quit()
