// One pane: a task's scene, a placement, its rollout and a completion's scores; its placement, player,
// verdicts and canvas are mixed in from their modules.

import { api, apiImage, decodeGif } from "./api.js";
import { Drawing } from "./draw.js";
import { Placement } from "./placement.js";
import { Playback } from "./playback.js";
import { $, cell, el, eventText, fmt, numberCell } from "./util.js";
import { Verdicts } from "./verdicts.js";

export class Pane {
  constructor(app, name) {
    this.app = app;
    this.name = name;
    this.root = document.getElementById("pane-template").content.firstElementChild.cloneNode(true);
    this.root.dataset.pane = name;
    this.root.setAttribute("aria-busy", "false");
    this.root.setAttribute("aria-label", `pane ${name.toUpperCase()}`);
    $(this.root, ".pane-name").textContent = name.toUpperCase();
    this.field(".expert").append(
      ...app.config.reward_experts.map((name) => el("option", { value: name, textContent: name })),
    );
    this.canvas = $(this.root, "canvas");
    this.ctx = this.canvas.getContext("2d");
    this.reset();
    this.bind();
  }

  reset() {
    this.taskImage = null;
    this.gifImage = null;
    this.action = null;
    this.outcome = null;
    this.frames = null;
    this.frame = 0;
    this.breakdown = null;
    this.ownOutcome = null;
    this.highlight = null;
    this.timer = null;
  }

  field(selector) {
    return $(this.root, selector);
  }

  bind() {
    const c = this.canvas;
    c.addEventListener("pointerdown", (e) => this.press(e));
    c.addEventListener("pointermove", (e) => this.move(e));
    c.addEventListener("pointerup", () => this.release());
    c.addEventListener("pointerleave", () => {
      this.field(".tip").hidden = true;
    });
    c.addEventListener("keydown", (e) => this.key(e));
    this.field(".action-form").addEventListener("submit", (e) => {
      e.preventDefault();
      this.run();
    });
    this.field(".reward-form").addEventListener("submit", (e) => {
      e.preventDefault();
      this.score();
    });
    this.field(".action").addEventListener("change", () => this.typed());
    this.field(".play").addEventListener("click", () => this.toggle());
    this.field(".frame").addEventListener("input", (e) => this.show(Number(e.target.value)));
    for (const f of [".completion", ".outcome-json", ".expert", ".tool"]) {
      this.field(f).addEventListener("change", () => this.app.save());
    }
  }

  // --- state in the URL ---
  state() {
    return {
      action: this.field(".action").value,
      tool: this.field(".tool").value,
      completion: this.field(".completion").value,
      outcome: this.field(".outcome-json").value,
      expert: this.field(".expert").value,
    };
  }

  restore(state) {
    this.field(".action").value = state.action || "";
    this.field(".completion").value = state.completion || "";
    this.field(".outcome-json").value = state.outcome || "";
    this.field(".own-outcome").open = Boolean(state.outcome);
    this.field(".expert").value = state.expert || "";
    if (state.tool) this.field(".tool").value = state.tool;
    this.action = this.readAction(false);
  }

  // --- the task ---
  async setTask(task) {
    this.stop();
    this.task = task;
    this.outcome = null;
    this.ownOutcome = null;
    this.breakdown = null;
    this.highlight = null;
    this.field(".verdicts").replaceChildren();
    this.field(".totals").replaceChildren();
    this.field(".outcome").replaceChildren();
    this.field(".experts").hidden = true;
    this.setError("");
    const tools = this.app.config.tools[task.env];
    this.field(".tool-label").hidden = !tools;
    this.field(".tool").replaceChildren(
      ...(tools || []).map((t) => el("option", { value: t, textContent: t })),
    );
    this.setFrames(null);
    this.taskImage = null;
    this.taskImage = await apiImage(task.image);
    this.draw();
  }

  objects() {
    if (this.ownOutcome) return this.ownOutcome.objects || [];
    return (this.outcome && this.outcome.objects) || (this.task && this.task.objects) || [];
  }

  events() {
    return (this.ownOutcome || this.outcome || {}).events || [];
  }

  // --- the rollout ---
  body() {
    const body = {
      env: this.task.env,
      task_id: this.task.task_id,
      action: this.action,
      action_space: "pixel",
    };
    if (!this.field(".tool-label").hidden) body.tool = this.field(".tool").value;
    return body;
  }

  async run(action) {
    if (action) this.propose(action);
    else this.action = this.readAction();
    if (!this.action || !this.task) return;
    this.setError("");
    this.stop();
    this.ownOutcome = null;
    const body = this.body();
    const query = new URLSearchParams({
      env: body.env,
      task_id: body.task_id,
      action: body.action.join(","),
      action_space: "pixel",
    });
    if (body.tool) query.set("tool", body.tool);
    this.app.save();
    await this.busy(async () => {
      const [outcome, gif] = await Promise.all([api("/simulate", body), api(`/simulate.gif?${query}`)]);
      this.outcome = outcome;
      this.setFrames(await decodeGif(gif), gif);
      this.showOutcome(outcome);
      this.play();
      this.busy(() => this.experts(body, outcome)); // not awaited: the verdicts need not wait for p
    });
  }

  async busy(fn) {
    // aria-busy while a request of this pane is out (screen readers and tests wait on it)
    this.pending = (this.pending || 0) + 1;
    this.root.setAttribute("aria-busy", "true");
    try {
      await fn();
    } catch (err) {
      this.setError(err.message);
    } finally {
      this.pending -= 1;
      if (!this.pending) this.root.setAttribute("aria-busy", "false");
    }
  }

  showOutcome(outcome) {
    const events = outcome.events || [];
    const find = (subject) => events.find((e) => e.subject === subject);
    const rows = [
      ["status", outcome.status + (outcome.invalid_reason ? ` (${outcome.invalid_reason})` : "")],
      ["steps", outcome.steps],
      [
        "executed",
        outcome.action
          ? `[${fmt(outcome.action.x)}, ${fmt(outcome.action.y)}, ${fmt(outcome.action.r)}]`
          : "—",
      ],
      ["first collision", find("ACTION") ? eventText(find("ACTION")) : "none"],
      ["chain", find("CHAIN") ? eventText(find("CHAIN")) : "none"],
    ];
    this.field(".outcome").replaceChildren(
      ...rows.flatMap(([k, v]) => [
        el("dt", { textContent: k }),
        el("dd", { textContent: fmt(v), className: k.replace(" ", "-") }),
      ]),
    );
  }

  async experts(body, outcome) {
    const table = this.field(".experts");
    const rows = [["sim (simulator's result)", outcome.status === "SOLVED" ? 1 : 0]];
    const config = this.app.config;
    const asks = [];
    if (config.expert_envs.includes(body.env)) {
      // every expert with a model (the server's registry); the learned one once per split
      for (const name of config.experts)
        if (name === config.learned_expert)
          for (const split of config.expert_splits)
            asks.push([`${name} ${split}`, { expert: name, expert_split: split }]);
        else asks.push([name, { expert: name }]);
    }
    const answers = await Promise.all(
      asks.map(([, extra]) =>
        api("/dqn", {
          env: body.env,
          task_id: body.task_id,
          actions: [body.action],
          action_space: "pixel",
          ...extra,
        }).then(
          (r) => r.p_success[0],
          (err) => err.message,
        ),
      ),
    );
    asks.forEach(([name], i) => rows.push([name, answers[i]]));
    $(table, "tbody").replaceChildren(
      ...rows.map(([name, p]) => el("tr", {}, cell("th", name, { scope: "row" }), numberCell(p))),
    );
    table.hidden = false;
  }

  // --- the completion ---
  async score() {
    this.setError("");
    let text = this.field(".completion").value;
    let item = {};
    if (text.trim().startsWith("{")) {
      try {
        item = JSON.parse(text);
      } catch (err) {
        this.setError(`completion: not a JSON line (${err.message})`);
        return;
      }
      if (typeof item.reward === "object" && item.reward !== null && item.completion === undefined) {
        return this.busy(async () => {
          // a `vaora reward` output line: its breakdown as scored
          if (item.task_id && item.task_id !== this.task.task_id)
            await this.app.loadTask(item.env || this.task.env, item.task_id);
          await this.showBreakdown(item.reward, null, item);
        });
      }
      text = item.completion;
    }
    const own = this.field(".outcome-json").value.trim();
    let base;
    try {
      base = own
        ? { outcome: JSON.parse(own) }
        : { env: item.env || this.task.env, task_id: item.task_id || this.task.task_id };
    } catch (err) {
      this.setError(`outcome: not JSON (${err.message})`);
      return;
    }
    base.completion = text || "";
    const expert = this.field(".expert").value || item.expert;
    if (expert) base.expert = expert;
    if (item.expert_split) base.expert_split = item.expert_split;
    if (!own && !this.field(".tool-label").hidden) base.tool = item.tool || this.field(".tool").value;
    this.app.save();
    await this.busy(async () => {
      if (!own && base.task_id !== this.task.task_id) await this.app.loadTask(base.env, base.task_id);
      const breakdown = await api("/reward", base);
      const presets = await this.presets(base, breakdown);
      await this.showBreakdown(breakdown, presets, base);
    });
  }

  async presets(base, breakdown) {
    // Every preset's totals come from the server, which alone defines them (service/vaora/presets.py).
    const config = this.app.config;
    const { results } = await api("/reward", {
      items: config.presets.map((name) => ({ ...base, reward: name })),
    });
    return {
      source: "from /reward, one item per preset",
      rows: config.presets.map((name, i) => {
        const r = results[i];
        return r.error ? [name, r.error.message, null, null] : [name, r.gated, r.grounding, r.score];
      }),
    };
  }

  setError(text) {
    this.field(".error").textContent = text;
  }
}

// The placement's, player's, verdicts' and canvas' methods are the pane's own (`this` is the pane).
for (const part of [Placement, Playback, Verdicts, Drawing])
  for (const name of Object.getOwnPropertyNames(part.prototype))
    if (name !== "constructor") Object.defineProperty(Pane.prototype, name, Object.getOwnPropertyDescriptor(part.prototype, name));
