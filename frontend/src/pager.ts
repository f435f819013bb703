/** Newer / older buttons under a paged table (lists are newest first), and which items are shown. */
import { h } from "./dom";

export interface PageInfo {
  total: number;
  offset: number;
  limit: number;
  items: unknown[];
}

export class Pager {
  readonly element: HTMLElement;
  /** The offset of the page shown; the next load asks for it. */
  offset = 0;
  private limit = 0;
  private readonly newer: HTMLButtonElement;
  private readonly older: HTMLButtonElement;
  private readonly range: HTMLElement;

  /** `load` fetches and draws the page at `offset`; `what` names the items ("runs"). */
  constructor(
    testid: string,
    private readonly what: string,
    load: () => void,
  ) {
    this.newer = h("button", { testid: `${testid}-newer` }, "‹ newer");
    this.older = h("button", { testid: `${testid}-older` }, "older ›");
    this.range = h("span", { class: "muted small", testid: `${testid}-range` });
    this.newer.addEventListener("click", () => {
      this.offset = Math.max(0, this.offset - this.limit);
      load();
    });
    this.older.addEventListener("click", () => {
      this.offset += this.limit;
      load();
    });
    this.element = h("div", { class: "row pager", testid }, this.newer, this.range, this.older);
  }

  show(page: PageInfo): void {
    this.offset = page.offset;
    this.limit = page.limit;
    const last = page.offset + page.items.length;
    this.range.textContent = page.items.length
      ? `${this.what} ${page.offset + 1}–${last} of ${page.total}`
      : `${page.total} ${this.what}`;
    this.newer.disabled = page.offset === 0;
    this.older.disabled = last >= page.total;
    this.element.hidden = page.offset === 0 && last >= page.total;
  }
}
