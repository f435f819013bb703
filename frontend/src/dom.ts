/** Small DOM builders so views read as a tree of elements, not string templates. */

type Child = Node | string | number | null | undefined | false;
type Attrs = Record<string, string | number | boolean | null | undefined | EventListener>;

export function h<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Attrs = {},
  ...children: Child[]
): HTMLElementTagNameMap[K] {
  const element = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs)) {
    if (value === null || value === undefined || value === false) continue;
    if (typeof value === "function") {
      element.addEventListener(name.replace(/^on/, ""), value);
    } else if (name === "testid") {
      element.dataset.testid = String(value);
    } else if (value === true) {
      element.setAttribute(name, "");
    } else {
      element.setAttribute(name, String(value));
    }
  }
  append(element, ...children);
  return element;
}

export function append(parent: Node, ...children: Child[]): void {
  for (const child of children) {
    if (child === null || child === undefined || child === false) continue;
    parent.appendChild(child instanceof Node ? child : document.createTextNode(String(child)));
  }
}

/** Replaces every child of `parent`. */
export function replace(parent: Node, ...children: Child[]): void {
  while (parent.firstChild) parent.removeChild(parent.firstChild);
  append(parent, ...children);
}

/** A labelled form field: the label text above its input. */
export function field(label: string, input: HTMLElement): HTMLLabelElement {
  return h("label", { class: "field" }, h("span", {}, label), input);
}

export function numberInput(
  name: string,
  value: number,
  opts: { min?: number; max?: number; step?: number | "any" } = {},
): HTMLInputElement {
  return h("input", {
    type: "number",
    name,
    value,
    min: opts.min,
    max: opts.max,
    step: opts.step ?? 1,
    testid: `input-${name}`,
  });
}

export function select(name: string, options: [value: string, label: string][]): HTMLSelectElement {
  return h(
    "select",
    { name, testid: `select-${name}` },
    ...options.map(([value, label]) => h("option", { value }, label)),
  );
}

/** A table from a header row and body rows; cells may be nodes. */
export function table(headers: string[], rows: Child[][], attrs: Attrs = {}): HTMLTableElement {
  return h(
    "table",
    attrs,
    h("thead", {}, h("tr", {}, ...headers.map((header) => h("th", {}, header)))),
    h("tbody", {}, ...rows.map((cells) => h("tr", {}, ...cells.map((cell) => h("td", {}, cell))))),
  );
}

/** The table, or a muted line saying there is nothing to list yet (`none`, e.g. "no runs yet"). */
export function tableOr(none: string, headers: string[], rows: Child[][], attrs: Attrs = {}): HTMLElement {
  return rows.length ? table(headers, rows, attrs) : h("p", { class: "muted" }, none);
}
