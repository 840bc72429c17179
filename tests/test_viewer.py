"""The viewer page in a real headless Chromium on a real server: every flow; its numbers equal the API's."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from service.vaora.presets import REWARD_PRESETS, get_preset

TASK = "00000:000"
ACTION = [80, 120, 12]  # drops onto the green ball of task 00000:000
TRACES = Path(__file__).parent / "data" / "paper_traces"
PAPER_TRACE = (TRACES / "phyre.txt").read_text()
PAPER_OUTCOME = json.loads((TRACES / "phyre_outcome.json").read_text())
WAIT_S = 90  # a generous bound for one page step (simulate + GIF + experts) on a busy 2-core machine


@pytest.fixture(scope="module")
def http(server: Any) -> Iterator[httpx.Client]:
    """A client that opens a connection per request: between two of its calls the page may work longer
    than the server keeps an idle connection, and reusing one the server is closing fails."""
    with httpx.Client(
        base_url=server.url, timeout=60, limits=httpx.Limits(max_keepalive_connections=0)
    ) as client:
        yield client


@pytest.fixture
def page(browser: Any, server: Any) -> Iterator[Any]:
    """The browser on a fresh /viewer; afterwards, the page must have logged no console error."""
    browser.get("about:blank")
    browser.get_log("browser")  # drop what earlier tests left
    yield browser
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == [], errors


def wait(driver: Any, condition: Callable[[Any], Any], what: str) -> Any:
    """Poll `condition(driver)` until it is truthy (or fail after WAIT_S, naming `what`)."""
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(
        driver, WAIT_S, poll_frequency=0.1, ignored_exceptions=(StaleElementReferenceException,)
    ).until(condition, message=what)


def open_viewer(driver: Any, server: Any, fragment: str = "") -> None:
    driver.get(f"{server.url}/viewer#{fragment}")
    wait(
        driver,
        lambda d: d.execute_script("return Boolean(window.vaoraViewer && window.vaoraViewer.ids)"),
        "the task list",
    )


def pane(driver: Any, name: str = "a") -> Any:
    """Pane A or B, once the page has made it."""
    return wait(driver, lambda d: find_all(d, f'section.pane[data-pane="{name}"]'), f"pane {name}")[0]


def find(root: Any, selector: str) -> Any:
    from selenium.webdriver.common.by import By

    return root.find_element(By.CSS_SELECTOR, selector)


def find_all(root: Any, selector: str) -> list[Any]:
    from selenium.webdriver.common.by import By

    return root.find_elements(By.CSS_SELECTOR, selector)


def load_task(driver: Any, task: str = TASK) -> None:
    box = find(driver, "#task")
    box.clear()
    box.send_keys(task + "\n")  # Enter submits the picker
    wait(driver, lambda d: find(d, "#description").text.startswith(task), f"task {task} loaded")


def idle(root: Any) -> bool:
    """The pane has no request out (its `aria-busy` is false)."""
    return root.get_attribute("aria-busy") == "false"


def run_shown(root: Any) -> str:
    """Wait until the pane shows an outcome and its experts' p; its status text."""
    return wait(
        root.parent, lambda d: idle(root) and (s := find_all(root, "dd.status")) and s[0].text, "the outcome"
    )


def set_text(driver: Any, element: Any, text: str) -> None:
    """Put a long text into a field at once (typing a whole trace key by key is slow)."""
    driver.execute_script(
        "arguments[0].value = arguments[1]; arguments[0].dispatchEvent(new Event('change'));", element, text
    )


def score_shown(root: Any) -> None:
    wait(root.parent, lambda d: idle(root) and find_all(root, ".components td[data-value]"), "the breakdown")


def components(root: Any) -> dict[str, Any]:
    """The components table as shown: key -> the value in its `data-value` (read in one go)."""
    rows = root.parent.execute_script(
        "return Array.from(arguments[0].querySelectorAll('.components tr[data-key]'))"
        ".map(tr => [tr.dataset.key, tr.querySelector('td[data-value]').dataset.value]);",
        root,
    )
    return {key: json.loads(value) for key, value in rows}


def verdicts(root: Any, section: str) -> list[tuple[str, str]]:
    """(line text, verdict) of each answer line of a section, as shown."""
    rows = root.parent.execute_script(
        "return Array.from(arguments[0].querySelectorAll(arguments[1]))"
        ".filter(tr => tr.querySelector('.reason'))"
        ".map(tr => [tr.querySelector('.text').textContent, tr.querySelector('.reason').textContent]);",
        root,
        f"table.verdict.{section} tbody tr",
    )
    return [tuple(row) for row in rows]


def pixel(driver: Any, root: Any, x: float, y: float) -> list[int]:
    """RGB of the scene canvas at scene pixel (x, y) (the canvas is drawn at 2x)."""
    return driver.execute_script(
        "const c = arguments[0]; return Array.from(c.getContext('2d')"
        ".getImageData(Math.round(arguments[1] * 2), Math.round(arguments[2] * 2), 1, 1).data).slice(0, 3);",
        find(root, "canvas"),
        x,
        y,
    )


def test_the_page_and_its_assets_are_served(http: httpx.Client) -> None:
    page_response = http.get("/viewer")
    assert page_response.status_code == 200 and page_response.headers["content-type"].startswith("text/html")
    assert '<script type="module" src="/viewer/viewer.js">' in page_response.text
    assert http.get("/viewer/viewer.js").headers["content-type"].startswith("text/javascript")
    assert http.get("/viewer/viewer.css").headers["content-type"].startswith("text/css")
    missing = http.get("/viewer/index.py")
    assert missing.status_code == 404 and missing.json()["error"]["code"] == "not_found"
    config = http.get("/viewer/config.json").json()
    assert config["presets"] == list(REWARD_PRESETS)
    assert config["gif"]["frame_every"]["phyre"] > 0 and "phyre" in config["envs"]


def test_load_click_drag_run_shows_what_the_api_says(page: Any, server: Any, http: httpx.Client) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    open_viewer(page, server)
    load_task(page)
    a = pane(page)
    canvas = find(a, "canvas")
    # Selenium offsets are from the element's centre; the canvas shows 256 px at 2x (plus a 1 px border).
    ActionChains(page).move_to_element_with_offset(canvas, 2 * 60 - 256, 2 * 100 - 256).click().perform()
    assert json.loads(find(a, ".action").get_attribute("value"))[:2] == pytest.approx([60, 100], abs=1)
    drag = ActionChains(page).move_to_element_with_offset(canvas, 2 * ACTION[0] - 256, 2 * ACTION[1] - 256)
    drag.click_and_hold().move_by_offset(2 * ACTION[2], 0).release().perform()
    placed = json.loads(find(a, ".action").get_attribute("value"))
    assert placed == pytest.approx(ACTION, abs=1)
    assert pixel(page, a, placed[0], placed[1])[0] > 200  # the proposed red ball is drawn there
    task = http.get(f"/tasks/phyre/{TASK}").json()
    green = next(o for o in task["objects"] if o["name"] == "GREEN BALL")
    ActionChains(page).move_to_element_with_offset(
        canvas, 2 * green["x"] - 256, 2 * green["y"] - 256
    ).perform()
    assert find(a, ".tip").is_displayed() and find(a, ".tip").text.startswith("GREEN BALL #")

    find(a, ".run").click()
    status = run_shown(a)
    outcome = http.post("/simulate", json={"task_id": TASK, "action": placed, "action_space": "pixel"}).json()
    assert status == outcome["status"]
    assert find(a, "dd.steps").text == str(outcome["steps"])
    action_event = next(e for e in outcome["events"] if e["subject"] == "ACTION")
    assert f"→ {action_event['target']}" in find(a, "dd.first-collision").text
    assert f"step {action_event['step']}" in find(a, "dd.first-collision").text

    # The GIF's frames are on the slider; each event has a mark on the frame where it happens.
    config = http.get("/viewer/config.json").json()
    stride = config["gif"]["frame_every"]["phyre"]
    frames = int(find(a, ".frame").get_attribute("max")) + 1
    assert frames > 2
    ticks = {t.text: int(t.get_attribute("data-frame")) for t in find_all(a, ".tick")}
    expected = {
        ("first collision" if e["subject"] == "ACTION" else "chain"): min(
            frames - 1, math.ceil(e["step"] / stride)
        )
        for e in outcome["events"]
    }
    assert ticks == expected
    find_all(a, ".tick")[0].click()
    assert find(a, ".frame").get_attribute("value") == str(ticks["first collision"])
    assert "first collision" in find(a, ".frame-info").text

    # p from each expert equals /dqn's.
    wait(
        page,
        lambda d: len(find_all(a, ".experts tbody tr")) == len(config["expert_splits"]) + 3,
        "the experts",
    )
    shown = {
        find(r, "th").text: json.loads(find(r, "td").get_attribute("data-value"))
        for r in find_all(a, ".experts tbody tr")
    }
    for split in config["expert_splits"]:
        p = http.post(
            "/dqn",
            json={"task_id": TASK, "actions": [placed], "action_space": "pixel", "expert_split": split},
        ).json()["p_success"][0]
        assert shown[f"dqn {split}"] == p
    for name in ("mc", "hybrid"):
        p = http.post(
            "/dqn", json={"task_id": TASK, "actions": [placed], "action_space": "pixel", "expert": name}
        ).json()["p_success"][0]
        assert shown[name] == p
    assert shown["sim (simulator's result)"] == (1 if outcome["status"] == "SOLVED" else 0)


def test_the_papers_trace_against_its_outcome(page: Any, server: Any, http: httpx.Client) -> None:
    open_viewer(page, server)
    load_task(page)
    a = pane(page)
    set_text(page, find(a, ".completion"), PAPER_TRACE)
    find(a, ".own-outcome summary").click()
    set_text(page, find(a, ".outcome-json"), json.dumps(PAPER_OUTCOME))
    find(a, ".score").click()
    score_shown(a)
    api = http.post("/reward", json={"outcome": PAPER_OUTCOME, "completion": PAPER_TRACE}).json()
    shown = components(a)
    assert shown == {k: api[k] for k in shown}
    assert shown["score"] == pytest.approx(2.422587, abs=1e-6)  # docs/reward.md, worked example 1
    assert find(a, ".components tr[data-key='score'] td").text == "2.422587"
    for section in ("scene", "collision", "placement"):
        assert verdicts(a, section) == [(v["text"], v["reason"]) for v in api["details"][section]]
    assert [r for _, r in verdicts(a, "scene")] == ["matched"] * 3

    # Each preset side by side, equal to the preset module's composition of the measured parts
    # (vaora-strict measures its own parts, which a paper breakdown does not hold).
    for name in (n for n in REWARD_PRESETS if not get_preset(n).strict):
        row = find(a, f".presets tr[data-preset='{name}']")
        gated, grounding, total = (json.loads(td.get_attribute("data-value")) for td in find_all(row, "td"))
        want = get_preset(name).combine(
            api["p_success"], api["r_grounding"], api["collision"], api["placement"], api["success"]
        )
        assert (gated, grounding) == pytest.approx(want, abs=1e-12)
        assert total == pytest.approx(sum(want), abs=1e-12)

    # Focusing a line highlights its matched object: the GREEN BALL's box, bbox [59, 82, 83, 106].
    green = next(r for r in find_all(a, "table.verdict.scene tbody tr") if "GREEN BALL" in r.text)
    assert "GREEN BALL #1" in green.text
    before = pixel(page, a, 58, 94)
    green.click()
    assert pixel(page, a, 58, 94) != before
    assert pixel(page, a, 58, 94) == [245, 163, 0]


def test_the_papers_trace_on_a_task_runs_its_action(page: Any, server: Any, http: httpx.Client) -> None:
    open_viewer(page, server)
    load_task(page)
    a = pane(page)
    set_text(page, find(a, ".completion"), PAPER_TRACE)
    find(a, ".score").click()
    score_shown(a)
    status = run_shown(a)
    api = http.post("/reward", json={"task_id": TASK, "completion": PAPER_TRACE}).json()
    assert components(a) == {k: api[k] for k in components(a)}
    assert status == api["status"]
    assert json.loads(find(a, ".action").get_attribute("value")) == api["action"] == [51, 39, 23]
    for section in ("scene", "collision", "placement"):
        assert verdicts(a, section) == [(v["text"], v["reason"]) for v in api["details"][section]]

    # A `vaora reward` output line (no completion, its breakdown under `reward`) is shown as scored.
    line = {"env": "phyre", "task_id": TASK, "reward": {**api, "score": 0.25}}
    set_text(page, find(a, ".completion"), json.dumps(line))
    find(a, ".score").click()
    wait(page, lambda d: components(a).get("score") == 0.25, "the output line's breakdown")
    assert verdicts(a, "scene") == [(v["text"], v["reason"]) for v in api["details"]["scene"]]


def test_keyboard_alone_places_runs_and_reads(page: Any, server: Any, http: httpx.Client) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys

    open_viewer(page, server)
    load_task(page)
    a = pane(page)
    canvas = find(a, "canvas")
    for _ in range(40):  # Tab from the task field reaches the scene
        if page.switch_to.active_element == canvas:
            break
        ActionChains(page).send_keys(Keys.TAB).perform()
    assert page.switch_to.active_element == canvas
    keys = ActionChains(page).send_keys(Keys.ARROW_RIGHT * 3, Keys.ARROW_UP, "++")
    keys.key_down(Keys.SHIFT).send_keys(Keys.ARROW_LEFT).key_up(Keys.SHIFT).perform()
    action = json.loads(find(a, ".action").get_attribute("value"))
    assert action == [128 + 3 - 10, 128 - 1, 12 + 2]
    ActionChains(page).send_keys(Keys.ENTER).perform()
    status = run_shown(a)
    outcome = http.post("/simulate", json={"task_id": TASK, "action": action, "action_space": "pixel"}).json()
    assert status == outcome["status"]


def test_a_permalink_reproduces_the_view_and_b_compares(page: Any, server: Any, http: httpx.Client) -> None:
    open_viewer(page, server)
    load_task(page)
    a = pane(page)
    set_text(page, find(a, ".completion"), PAPER_TRACE)
    find(a, ".score").click()
    score_shown(a)
    find(page, "#compare").click()
    b = pane(page, "b")
    assert b.is_displayed()
    other = PAPER_TRACE.replace("[51, 39, 23]", str(ACTION))
    set_text(page, find(b, ".completion"), other)
    find(b, ".score").click()
    score_shown(b)
    run_shown(b)
    want_a = http.post("/reward", json={"task_id": TASK, "completion": PAPER_TRACE}).json()
    want_b = http.post("/reward", json={"task_id": TASK, "completion": other}).json()
    delta = find(b, ".components tr[data-key='score'] td.delta").text
    assert float(delta) == pytest.approx(want_b["score"] - want_a["score"], abs=1e-6)

    link = find(page, "#permalink").get_attribute("href")
    page.get("about:blank")
    page.get(link)
    a, b = pane(page), pane(page, "b")
    score_shown(a)
    score_shown(b)
    wait(page, lambda d: run_shown(b), "B's rollout")
    assert components(a) == {k: want_a[k] for k in components(a)}
    assert components(b) == {k: want_b[k] for k in components(b)}
    assert json.loads(find(b, ".action").get_attribute("value")) == ACTION
    assert find(page, "#task").get_attribute("value") == TASK


def test_split_and_template_filter_the_task_list(page: Any, server: Any, http: httpx.Client) -> None:
    from selenium.webdriver.support.ui import Select

    open_viewer(page, server)
    Select(find(page, "#split")).select_by_value("cross1-test")
    ids = http.get("/tasks", params={"env": "phyre", "split": "cross1-test"}).json()["task_ids"]
    wait(page, lambda d: find(d, "#task-count").text == f"{len(ids)} tasks", "the split's tasks")
    template = ids[0].split(":")[0]
    Select(find(page, "#template")).select_by_value(template)
    listed = [o.get_attribute("value") for o in find_all(page, "#task-ids option")]
    assert listed == [i for i in ids if i.startswith(template + ":")]
    assert find(page, "#task-count").text == f"{len(listed)} tasks"


def test_a_bad_action_is_named_and_kept(page: Any, server: Any) -> None:
    open_viewer(page, server)
    load_task(page)
    a = pane(page)
    field = find(a, ".action")
    field.clear()
    field.send_keys("[10, 20]")
    find(a, ".run").click()
    assert "action: give three numbers" in find(a, ".error").text
    assert field.get_attribute("value") == "[10, 20]"
    assert find_all(a, "dd.status") == []  # nothing was run


def test_the_virtual_tools_tool_picker_runs_the_chosen_tool(page: Any, server: Any, http: httpx.Client) -> None:
    """A Virtual Tools task shows a tool choice (the level's three tools); the run uses the chosen one.

    At [60, 60] of level Basic the square (obj2) falls onto the black bar and the trapezoid (obj1) onto
    the green ball, so the first collision the page shows names the tool that was run.
    """
    from selenium.webdriver.support.ui import Select

    open_viewer(page, server, "env=vtools")
    load_task(page, "Basic")
    a = pane(page)
    picker = find(a, ".tool")
    assert find(a, ".tool-label").is_displayed()
    config = http.get("/viewer/config.json").json()
    assert [o.get_attribute("value") for o in Select(picker).options] == config["tools"]["vtools"]
    targets = {}
    for tool in ("obj2", "obj1"):
        outcome = http.post("/simulate", json={"env": "vtools", "task_id": "Basic", "action": [60, 60],
                                               "action_space": "pixel", "tool": tool}).json()
        targets[tool] = next(e for e in outcome["events"] if e["subject"] == "ACTION")["target"]
        Select(picker).select_by_value(tool)
        set_text(page, find(a, ".action"), "[60, 60]")
        find(a, ".run").click()
        wait(page, lambda d: idle(a) and f"→ {targets[tool]}" in find(a, "dd.first-collision").text,
             f"the first collision of {tool}: {targets[tool]}")
        assert find(a, "dd.status").text == outcome["status"]
        assert f"a.tool={tool}" in page.current_url  # the permalink keeps the choice
    assert targets == {"obj2": "BLACK BAR", "obj1": "GREEN BALL"}  # so the page showed each tool's own run
