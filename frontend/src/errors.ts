/**
 * The alert banner where every failed action says why: refused by the server (its status and message),
 * or the server not reached (a network error). A call abandoned on leaving its view shows nothing.
 */
import { Aborted, ApiError } from "./api";
import { h } from "./dom";

/** One line for `action` failing with `err`. */
export function failureText(action: string, err: unknown): string {
  if (err instanceof ApiError && err.unreachable) return `${action} failed: ${err.message}`;
  const message = err instanceof Error ? err.message : String(err);
  if (err instanceof ApiError) return `${action} refused by the server (${err.status}): ${message}`;
  return `${action} failed: ${message}`;
}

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
    if (err instanceof Aborted) return;
    this.text.textContent = failureText(action, err);
    this.element.dataset.kind = err instanceof ApiError && err.unreachable ? "unreachable" : "refused";
    this.element.hidden = false;
  }

  clear(): void {
    this.element.hidden = true;
    this.text.textContent = "";
    delete this.element.dataset.kind;
  }

  /** Runs `fn`, clearing the banner first and showing why if it throws. */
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
