/**
 * Hash routing: `#/live`, `#/data`, `#/runs/<id>`, `#/models`, `#/models/<id>`, `#/policies`,
 * `#/experiment`, `#/experiment/<id>`, `#/calibration`. Each view is drawn into an element of its own with an API of its own: leaving it
 * aborts its calls, tears it down and detaches its element, so nothing it still does reaches the next.
 */
import { apiWith } from "./api";
import type { AppContext, View } from "./context";
import { h } from "./dom";

export interface Route {
  name: string;
  title: string;
  view: View;
}

export interface Router {
  /** Draws the current route's view afresh (and follows the address bar from then on). */
  show: () => void;
  /** Tears the view down and leaves `root` empty until the next `show` (signing out). */
  leave: () => void;
}

export function startRouter(
  routes: Route[],
  root: HTMLElement,
  ctx: AppContext,
  onChange: (name: string) => void,
): Router {
  let active = false;
  let teardown: () => void = () => undefined;
  const clear = () => {
    teardown();
    teardown = () => undefined;
    root.replaceChildren();
  };
  const show = () => {
    active = true;
    const [name, ...args] = window.location.hash.replace(/^#\/?/, "").split("/");
    const route = routes.find((r) => r.name === name);
    if (!route) {
      window.location.replace(`#/${routes[0].name}`);
      return;
    }
    clear();
    ctx.errors.clear();
    document.title = `Gyre · ${route.title}`;
    root.dataset.view = route.name;
    const body = h("div", { class: "view-body" });
    root.append(body);
    const calls = new AbortController();
    const tearView = route.view(body, { ...ctx, api: apiWith(calls.signal) }, args.filter(Boolean));
    teardown = () => {
      calls.abort();
      tearView();
      body.remove();
    };
    onChange(route.name);
  };
  window.addEventListener("hashchange", () => active && show());
  const leave = () => {
    active = false;
    clear();
  };
  return { show, leave };
}
