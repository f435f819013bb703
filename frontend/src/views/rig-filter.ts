/**
 * A select of the rigs with data in this database (GET /api/rigs), "every rig" first, for the lists that
 * show every rig's runs and models while this server drives only its own.
 */
import type { AppContext } from "../context";
import { date } from "../format";
import { field, h, replace } from "../dom";
import type { RigListing } from "../types";

const EVERY_RIG = "";

/** Who drives the rig now, as an option's label and title say it. */
export function rigDriver(rig: RigListing): string {
  if (rig.this_server) return "this server";
  if (!rig.lease || !rig.lease.live) return "no server now";
  return `${rig.lease.host} pid ${rig.lease.pid}, heartbeat ${date(rig.lease.renewed_at)}`;
}

export class RigFilter {
  readonly element: HTMLLabelElement;
  private readonly select: HTMLSelectElement;

  /** `onChange` runs when another rig (or every rig) is chosen. */
  constructor(
    private readonly ctx: AppContext,
    testid: string,
    onChange: () => void,
  ) {
    this.select = h("select", { name: "rig", testid }, h("option", { value: EVERY_RIG }, "every rig"));
    this.select.addEventListener("change", onChange);
    this.element = field("rig", this.select);
  }

  /** The chosen rig's name, or undefined for every rig. */
  get rig(): string | undefined {
    return this.select.value === EVERY_RIG ? undefined : this.select.value;
  }

  /** Fills the options afresh, keeping the chosen rig while it is listed. */
  async load(): Promise<void> {
    const rigs = await this.ctx.errors.guard("Load rigs", () => this.ctx.api.rigs());
    if (!rigs) return;
    const previous = this.select.value;
    replace(
      this.select,
      h("option", { value: EVERY_RIG }, "every rig"),
      ...rigs.map((rig) =>
        h(
          "option",
          { value: rig.name, title: rigDriver(rig) },
          `${rig.name} (${rig.runs} runs${rig.this_server ? ", this server" : ""})`,
        ),
      ),
    );
    this.select.value = rigs.some((rig) => rig.name === previous) ? previous : EVERY_RIG;
  }
}
