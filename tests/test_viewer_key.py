"""The viewer on a server that needs a key: the page asks for it once, keeps it in the tab's
sessionStorage, and sends it on every API call (pictures included), in a real headless Chromium."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest

from conftest import Server, start_server

KEY = "viewer-key-123"
TASK = "00000:000"
WAIT_S = 90  # one page step on a busy 2-core machine


@pytest.fixture(scope="module")
def keyed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = start_server(tmp_path_factory.mktemp("viewer-key"), VAORA_API_KEY=KEY, VAORA_ENVS="phyre")
    yield srv
    srv.stop()


def _wait(driver: Any, condition: Callable[[Any], Any], what: str) -> Any:
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, WAIT_S, poll_frequency=0.1).until(condition, message=what)


def _find(driver: Any, selector: str) -> Any:
    from selenium.webdriver.common.by import By

    return driver.find_element(By.CSS_SELECTOR, selector)


def test_the_page_is_open_and_the_api_behind_the_key(keyed: Server) -> None:
    assert httpx.get(keyed.url + "/viewer").status_code == 200
    assert httpx.get(keyed.url + "/viewer/viewer.js").status_code == 200
    assert httpx.get(keyed.url + "/tasks", params={"env": "phyre"}).status_code == 401


def test_the_key_is_asked_once_kept_in_the_tab_and_sent(browser: Any, keyed: Server) -> None:
    browser.get("about:blank")
    browser.get(keyed.url + "/viewer")
    _wait(browser, lambda d: _find(d, "#key-form").is_displayed(), "the key form")
    assert not browser.execute_script("return Boolean(window.vaoraViewer.ids)")  # nothing loaded without it
    box = _find(browser, "#api-key")
    box.send_keys(KEY + "\n")
    _wait(browser, lambda d: d.execute_script("return Boolean(window.vaoraViewer.ids)"), "the task list")
    assert browser.execute_script("return sessionStorage.getItem('vaora-api-key')") == KEY
    assert not _find(browser, "#key-form").is_displayed()
    task = _find(browser, "#task")
    task.clear()
    task.send_keys(TASK + "\n")
    _wait(browser, lambda d: _find(d, "#description").text.startswith(TASK), "the task")
    # the scene's PNG came through the API with the key (an <img src> could not have sent it)
    _wait(browser, lambda d: d.execute_script(
        "const p = window.vaoraViewer.panes[0]; return Boolean(p.taskImage && p.taskImage.naturalWidth)"),
        "the task's picture")
    # a reload in the same tab needs no key again
    browser.get(keyed.url + "/viewer")
    _wait(browser, lambda d: d.execute_script("return Boolean(window.vaoraViewer.ids)"), "the task list again")
    assert not _find(browser, "#key-form").is_displayed()
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE" and "401" not in e["message"]]
    assert errors == [], errors
