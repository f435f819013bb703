/** The fitted models, newest first, every rig's or those fitted on one rig's runs; each opens its page. */
import type { AppContext } from "../context";
import { h, tableOr } from "../dom";
import { date, num, theta } from "../format";
import { Pager } from "../pager";
import { RigFilter } from "./rig-filter";

export function modelsList(ctx: AppContext): { element: HTMLElement; load: () => Promise<void> } {
  const list = h("div", { class: "table-wrap", testid: "models-table" });
  const pager = new Pager("models-pager", "models", () => void load());
  const rigFilter = new RigFilter(ctx, "models-rig", () => {
    pager.offset = 0;
    void load();
  });

  async function load(): Promise<void> {
    const [page] = await Promise.all([
      ctx.errors.guard("Load models", () => ctx.api.models({ offset: pager.offset, rig: rigFilter.rig })),
      rigFilter.load(),
    ]);
    if (!page) return;
    pager.show(page);
    list.replaceChildren(
      tableOr(
        "no models yet",
        ["model", "fitted", "runs", "rigs", "features", "α", "N_s", "method", "θ", "R̂", "transitions", ""],
        page.items.map((m) => [
          String(m.id),
          date(m.created_at),
          m.run_ids.join(", "),
          h("span", { class: "rig", testid: `model-rigs-${m.id}` }, m.rigs.join(", ")),
          m.features.join(", "),
          String(m.alpha),
          String(m.n_states),
          m.method,
          theta(m.theta, m.theta_is_infinite),
          num(m.r_hat),
          String(m.transitions_used),
          h("a", { href: `#/models/${m.id}`, testid: `open-model-${m.id}` }, "open"),
        ]),
      ),
    );
  }

  return { element: h("div", {}, h("div", { class: "row" }, rigFilter.element), list, pager.element), load };
}
