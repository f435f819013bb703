/** Hash routing (the returned function draws the current view afresh): `#/live`, `#/data`, `#/runs/<id>`, `#/models`, `#/models/<id>`, `#/policies`, `#/calibration`. */
import type { AppContext, View } from "./context";

export interface Route {
  name: string;
  title: string;
  view: View;
}

export function startRouter(
  routes: Route[],
  root: HTMLElement,
  ctx: AppContext,
  onChange: (name: string) => void,
): () => void {
  let teardown: () => void = () => undefined;
  const show = () => {
    const [name, ...args] = window.location.hash.replace(/^#\/?/, "").split("/");
    const route = routes.find((r) => r.name === name);
    if (!route) {
      window.location.replace(`#/${routes[0].name}`);
      return;
    }
    teardown();
    root.replaceChildren();
    ctx.errors.clear();
    document.title = `Gyre · ${route.title}`;
    root.dataset.view = route.name;
    teardown = route.view(root, ctx, args.filter(Boolean));
    onChange(route.name);
  };
  window.addEventListener("hashchange", show);
  show();
  return show;
}
