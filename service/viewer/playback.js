// A pane's rollout player: the GIF's frames, the event ticks on the track, play and pause.

import { $, el, eventText } from "./util.js";

export class Playback {
  setFrames(frames, gif) {
    this.frames = frames;
    this.gifImage = null;
    const slider = this.field(".frame");
    slider.max = String(frames ? frames.length - 1 : 0);
    slider.value = "0";
    slider.disabled = !frames;
    this.field(".play").disabled = !frames;
    this.field(".ticks").replaceChildren();
    this.field(".frame-info").textContent = "";
    if (!frames && gif) this.gifFallback(gif);
    if (frames) for (const [i, e] of this.events().entries()) this.tick(i, e);
    this.frame = 0;
  }

  gifFallback(gif) {
    // no ImageDecoder: let the browser animate the GIF as a picture
    this.gifImage = new Image();
    this.gifImage.onload = () => this.draw();
    this.gifImage.src = URL.createObjectURL(new Blob([gif], { type: "image/gif" }));
  }

  stride() {
    return this.app.config.gif.frame_every[this.task.env] || 1;
  }

  // Frames are recorded every `stride` steps from step 0, and once more at the end.
  frameOf(step) {
    return Math.min(this.frames.length - 1, Math.ceil(step / this.stride()));
  }

  stepText(frame) {
    // the last frame is the end: solved, step 1000, or the step everything fell asleep
    return frame === this.frames.length - 1
      ? `end (the outcome's steps: ${this.outcome.steps})`
      : `step ${frame * this.stride()}`;
  }

  tick(i, event) {
    const frame = this.frameOf(event.step);
    const label = event.subject === "ACTION" ? "first collision" : "chain";
    const button = el("button", {
      type: "button",
      className: `tick tick-${event.subject.toLowerCase()}`,
      textContent: label,
      title: eventText(event),
    });
    button.dataset.frame = String(frame);
    button.style.left = `${(frame / Math.max(1, this.frames.length - 1)) * 100}%`;
    button.addEventListener("click", () => {
      this.stop();
      this.highlight = { kind: "event", index: i };
      this.show(frame);
    });
    this.field(".ticks").append(button);
  }

  show(frame) {
    this.frame = frame;
    this.field(".frame").value = String(frame);
    const marks = this.events()
      .filter((e) => this.frameOf(e.step) === frame)
      .map((e) => (e.subject === "ACTION" ? "first collision" : "chain"));
    this.field(".frame-info").textContent =
      `frame ${frame + 1}/${this.frames.length} · ${this.stepText(frame)}` +
      (marks.length ? ` · ${marks.join(", ")}` : "");
    this.draw();
  }

  play() {
    if (!this.frames) return;
    this.stop();
    if (this.frame >= this.frames.length - 1) this.show(0);
    this.field(".play").textContent = "Pause";
    this.timer = setInterval(() => {
      if (this.frame >= this.frames.length - 1) {
        this.stop();
        return;
      }
      this.show(this.frame + 1);
    }, this.app.config.gif.frame_ms);
  }

  stop() {
    if (this.timer) clearInterval(this.timer);
    this.timer = null;
    this.field(".play").textContent = "Play";
  }

  toggle() {
    if (this.timer) this.stop();
    else this.play();
  }
}
