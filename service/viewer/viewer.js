// The vaora viewer: a task's scene, a placement, its rollout and a completion's verdicts, over the
// public HTTP API only (docs/api.md). No framework and no build step; the state lives in the URL
// fragment, so a copied address reproduces the view (docs/viewer.md).
// This module is the page's app (task picker, panes, permalink); api.js, pane.js, playback.js,
// verdicts.js, draw.js and util.js are its parts.

import { api } from "./api.js";
import { Pane } from "./pane.js";
import { $, el, fmt } from "./util.js";

class App {
  constructor() {
    this.panes = [];
    this.byId = (id) => document.getElementById(id);
  }

  async start() {
    try {
      this.config = await api("/viewer/config.json");
      this.byId("env").replaceChildren(
        ...this.config.envs.map((e) => el("option", { value: e, textContent: e })),
      );
      this.panes = ["a", "b"].map((name) => new Pane(this, name));
      this.byId("panes").append(...this.panes.map((p) => p.root));
      this.bind();
      this.ready();
      await this.restore(new URLSearchParams(location.hash.slice(1)));
    } catch (err) {
      this.byId("page-error").textContent = err.message;
    }
  }

  bind() {
    this.byId("env").addEventListener("change", () => this.guard(() => this.loadEnv(this.byId("env").value)));
    this.byId("split").addEventListener("change", () => this.guard(() => this.loadIds()));
    this.byId("template").addEventListener("change", () => this.filterIds());
    this.byId("picker").addEventListener("submit", (e) => {
      e.preventDefault();
      this.guard(() => this.loadTask(this.byId("env").value, this.byId("task").value.trim()));
    });
    this.byId("compare").addEventListener("change", () => {
      this.layout();
      this.save();
    });
  }

  async guard(fn) {
    this.byId("page-error").textContent = "";
    try {
      await fn();
    } catch (err) {
      this.byId("page-error").textContent = err.message;
    }
  }

  async ready() {
    const node = this.byId("ready");
    const r = await fetch("/readyz")
      .then((res) => res.json())
      .catch(() => null);
    if (!r) {
      node.textContent = "server: no answer";
      return;
    }
    const tasks = Object.entries(r.tasks || {})
      .map(([env, n]) => `${env} ${n} tasks`)
      .join(", ");
    node.textContent = r.ready
      ? `ready · ${r.workers.length} workers · ${tasks}`
      : `not ready: ${r.reasons.join("; ")}`;
  }

  async loadEnv(env, split = "") {
    this.byId("env").value = env;
    const list = await api(`/tasks?${new URLSearchParams({ env })}`);
    this.byId("split").replaceChildren(
      el("option", { value: "", textContent: "all" }),
      ...list.splits.map((s) => el("option", { value: s, textContent: s })),
    );
    this.byId("split").value = split;
    await this.loadIds();
  }

  async loadIds() {
    const env = this.byId("env").value,
      split = this.byId("split").value;
    const query = new URLSearchParams({ env });
    if (split) query.set("split", split);
    this.ids = (await api(`/tasks?${query}`)).task_ids;
    const templates = [...new Set(this.ids.filter((id) => id.includes(":")).map((id) => id.split(":")[0]))];
    const keep = this.byId("template").value;
    this.byId("template").replaceChildren(
      el("option", { value: "", textContent: "all" }),
      ...templates.map((t) => el("option", { value: t, textContent: t })),
    );
    this.byId("template").value = templates.includes(keep) ? keep : "";
    this.filterIds();
  }

  filterIds() {
    const template = this.byId("template").value;
    const ids = template ? this.ids.filter((id) => id.startsWith(`${template}:`)) : this.ids;
    this.byId("task-ids").replaceChildren(...ids.map((id) => el("option", { value: id })));
    this.byId("task-count").textContent = `${ids.length} tasks`;
  }

  async loadTask(env, taskId) {
    if (!taskId) throw new Error("task: give a task id (the list under the field has them)");
    if (env !== this.byId("env").value) await this.loadEnv(env);
    const task = await api(`/tasks/${encodeURIComponent(env)}/${encodeURIComponent(taskId)}`);
    this.task = task;
    this.byId("task").value = taskId;
    this.byId("description").textContent =
      `${task.task_id}: ${task.description || ""} · goal: ${task.goal.object1} ${task.goal.relation} ${task.goal.object2}`;
    await Promise.all(this.panes.map((p) => p.setTask(task)));
    this.save();
  }

  layout() {
    const compare = this.byId("compare").checked;
    this.panes[1].root.hidden = !compare;
    this.byId("panes").classList.toggle("compare", compare);
    this.compareTotals();
  }

  compareTotals() {
    // B − A for every numeric component both have
    const [a, b] = this.panes;
    const on = this.byId("compare").checked && a.breakdown && b.breakdown;
    for (const tr of b.root.querySelectorAll(".components tr[data-key]")) {
      const key = tr.dataset.key,
        td = $(tr, ".delta");
      const d = on && typeof a.breakdown[key] === "number" ? b.breakdown[key] - a.breakdown[key] : null;
      td.textContent = d === null ? "" : `${d > 0 ? "+" : ""}${fmt(d)}`;
      td.className = `delta${d > 0 ? " up" : d < 0 ? " down" : ""}`;
    }
  }

  save() {
    const state = new URLSearchParams();
    const put = (k, v) => {
      if (v) state.set(k, v);
    };
    put("env", this.byId("env").value);
    put("split", this.byId("split").value);
    put("template", this.byId("template").value);
    put("task", this.task && this.task.task_id);
    if (this.byId("compare").checked) state.set("compare", "1");
    for (const pane of this.panes)
      for (const [k, v] of Object.entries(pane.state())) put(`${pane.name}.${k}`, v);
    history.replaceState(null, "", `#${state}`);
    this.byId("permalink").href = location.href;
  }

  async restore(state) {
    const env = state.get("env") || this.config.envs[0];
    this.byId("template").value = "";
    await this.loadEnv(env, state.get("split") || "");
    if (state.get("template")) {
      this.byId("template").value = state.get("template");
      this.filterIds();
    }
    this.byId("compare").checked = state.get("compare") === "1";
    this.layout();
    const task = state.get("task");
    if (!task) {
      this.save();
      return;
    }
    await this.loadTask(env, task);
    for (const pane of this.panes) {
      const get = (k) => state.get(`${pane.name}.${k}`) || "";
      pane.restore({
        action: get("action"),
        tool: get("tool"),
        completion: get("completion"),
        outcome: get("outcome"),
        expert: get("expert"),
      });
      if (pane.state().completion) await pane.score();
      else if (pane.action) await pane.run();
      else pane.draw();
    }
    this.save();
  }
}

const app = new App();
window.vaoraViewer = app; // for the console and the page tests
app.start();
