/** The alert banner where every refused action shows the server's message. */
import { ApiError } from "./api";
import { h } from "./dom";

export class ErrorBanner {
  readonly element: HTMLDivElement;
  private readonly text: HTMLSpanElement;

  constructor() {
    this.text = h("span", { class: "error-text" });
    this.element = h(
      "div",
      { class: "error", role: "alert", testid: "error-message", hidden: true },
      this.text,
      h("button", { class: "link", "aria-label": "dismiss", onclick: () => this.clear() }, "×"),
    );
  }

  show(action: string, err: unknown): void {
    const message = err instanceof ApiError || err instanceof Error ? err.message : String(err);
    const status = err instanceof ApiError && err.status ? ` (${err.status})` : "";
    this.text.textContent = `${action} refused${status}: ${message}`;
    this.element.hidden = false;
  }

  clear(): void {
    this.element.hidden = true;
    this.text.textContent = "";
  }

  /** Runs `fn`, clearing the banner first and showing the server's message if it throws. */
  async guard<T>(action: string, fn: () => Promise<T>): Promise<T | undefined> {
    this.clear();
    try {
      return await fn();
    } catch (err) {
      this.show(action, err);
      return undefined;
    }
  }
}
