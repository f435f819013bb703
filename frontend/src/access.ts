/**
 * The viewer's read-only UI: every control marked `data-operator`, or inside an element so marked (it
 * changes the rig's or the server's state, or fills a form that does), is disabled while a viewer is
 * signed in, including controls a view draws or re-enables later. E-stop is never marked: anyone
 * watching may stop the arm.
 */
import type { Role } from "./types";

const CONTROLS = ":is(button, input, select, textarea)";
const OPERATOR_ONLY = `[data-operator]${CONTROLS}, [data-operator] ${CONTROLS}`;
const VIEWER_TITLE = "viewers may watch and press e-stop, nothing else";

type Control = HTMLButtonElement | HTMLInputElement | HTMLSelectElement | HTMLTextAreaElement;

export class AccessGuard {
  private role: Role | null = null;
  private readonly observer = new MutationObserver(() => this.apply());

  constructor(private readonly root: HTMLElement) {
    this.observer.observe(root, {
      subtree: true,
      childList: true,
      attributes: true,
      attributeFilter: ["disabled"],
    });
  }

  setRole(role: Role | null): void {
    this.role = role;
    document.body.dataset.role = role ?? "";
    this.apply();
  }

  private apply(): void {
    if (this.role !== "viewer") return;
    for (const control of this.root.querySelectorAll<Control>(OPERATOR_ONLY)) {
      if (control.disabled) continue;
      control.disabled = true;
      control.title = VIEWER_TITLE;
    }
  }
}
