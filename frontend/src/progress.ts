/** A progress bar of work done of planned (revolutions, a fit's stages), its numbers as data attributes for tests. */
import { h } from "./dom";

export class ProgressBar {
  readonly element: HTMLDivElement;
  private readonly fill: HTMLDivElement;
  private readonly label: HTMLSpanElement;

  constructor(testid = "progress-bar") {
    this.fill = h("div", { class: "progress-fill" });
    this.label = h("span", { class: "progress-label" }, "—");
    this.element = h(
      "div",
      { class: "progress", role: "progressbar", testid, "aria-valuemin": 0 },
      this.fill,
      this.label,
    );
    this.clear();
  }

  /** Shows `done` of `planned` `unit`; a null `planned` means open-ended (a control run). */
  set(done: number, planned: number | null, text = "", unit = "revolutions"): void {
    const fraction = planned ? Math.min(1, done / planned) : 0;
    this.element.classList.toggle("indeterminate", planned === null);
    this.fill.style.width = planned === null ? "100%" : `${(fraction * 100).toFixed(1)}%`;
    this.element.dataset.done = String(done);
    this.element.dataset.planned = planned === null ? "" : String(planned);
    this.element.setAttribute("aria-valuenow", String(done));
    if (planned !== null) this.element.setAttribute("aria-valuemax", String(planned));
    const count = planned === null ? `${done} ${unit}` : `${done} / ${planned} ${unit}`;
    this.label.textContent = text ? `${count} · ${text}` : count;
  }

  clear(text = "no run"): void {
    this.element.classList.remove("indeterminate");
    this.fill.style.width = "0%";
    this.element.dataset.done = "0";
    this.element.dataset.planned = "";
    this.label.textContent = text;
  }
}
