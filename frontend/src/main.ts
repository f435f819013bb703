/**
 * Gyre's browser UI: the header (e-stop, views, the rig this server drives and its mode, live link, who is
 * signed in), the error banner, and the routed view — or the sign-in box while nobody is signed in.
 */
import "uplot/dist/uPlot.min.css";
import "./style.css";
import { AccessGuard } from "./access";
import { api } from "./api";
import type { AppContext } from "./context";
import { h } from "./dom";
import { ErrorBanner } from "./errors";
import { type LinkState, LiveSocket } from "./live-socket";
import { RigStatus } from "./rig-status";
import { type Route, type Router, startRouter } from "./router";
import { Session } from "./session";
import { SignInBox } from "./sign-in";
import { TraceBuffer } from "./trace-buffer";
import { calibrationView } from "./views/calibration";
import { dataView } from "./views/data";
import { experimentView } from "./views/experiment";
import { liveView } from "./views/live";
import { modelsView } from "./views/models";
import { policiesView } from "./views/policies";
import { runView } from "./views/run-page";

const routes: Route[] = [
  { name: "live", title: "Live", view: liveView },
  { name: "data", title: "Data", view: dataView },
  { name: "models", title: "Models", view: modelsView },
  { name: "policies", title: "Policies", view: policiesView },
  { name: "experiment", title: "Experiment", view: experimentView },
  { name: "calibration", title: "Calibration", view: calibrationView },
];

// Pages opened from a list rather than the header: #/runs/<id>.
const pages: Route[] = [{ name: "runs", title: "Run", view: runView }];

const TRACE_WINDOW_S = 30;

const live = new LiveSocket();
const ctx: AppContext = {
  live,
  rig: new RigStatus(live),
  errors: new ErrorBanner(),
  trace: new TraceBuffer(TRACE_WINDOW_S),
  api,
};
live.subscribe((message) => {
  if (message.type === "frame") ctx.trace.addFrame(message);
  else if (message.type === "revolution") ctx.trace.addRevolution(message);
});

const links = routes.map((route) =>
  h("a", { href: `#/${route.name}`, testid: `nav-${route.name}` }, route.title),
);
const rigName = h("span", { class: "rig", testid: "rig-name", title: "the rig this server drives" }, "…");
const mode = h("span", { class: "mode", testid: "mode" }, "…");
const estopReason = h("span", { class: "estop-reason", testid: "estop-reason" });
const socketState = h("span", { class: "socket", testid: "live-connection" }, "live: connecting");
const viewRoot = h("main", { id: "view", hidden: true });
// Escape: the one key that types nothing, so it stops the rig from any view and any field (README, UI).
const ESTOP_KEY = "Escape";
const estop = h(
  "button",
  {
    class: "danger estop",
    testid: "estop",
    "aria-keyshortcuts": ESTOP_KEY,
    title: "stop the arm now (the Esc key, from any view); Reset on Live clears it",
    onclick: () => void emergencyStop(),
  },
  "EMERGENCY STOP ",
  h("kbd", {}, "Esc"),
);
// The header's e-stop, views and the rig's state, shown only while someone is signed in.
const signedInOnly = [
  estop,
  h("nav", {}, ...links),
  h("span", { class: "spacer" }),
  // Each label with its value, so that a wrapping header keeps them on one line.
  h("span", { class: "labelled" }, h("span", { class: "muted" }, "rig"), rigName),
  h("span", { class: "labelled" }, h("span", { class: "muted" }, "mode"), mode),
  estopReason,
  socketState,
];
const session = new Session();
const signInBox = new SignInBox((token) => session.signIn(token));
const role = h("span", { class: "role", testid: "role" });
const signOut = h(
  "button",
  { class: "link", testid: "sign-out", onclick: () => void session.signOut() },
  "sign out",
);

document
  .getElementById("app")!
  .append(
    h("header", {}, h("span", { class: "brand" }, "Gyre"), ...signedInOnly, role, signOut),
    ctx.errors.element,
    signInBox.element,
    viewRoot,
  );

ctx.rig.subscribe((rig) => {
  rigName.textContent = rig.rig_name;
  mode.textContent = rig.mode;
  mode.dataset.mode = rig.mode;
  estopReason.textContent = rig.estop_reason ?? "";
});
live.onStatus((link) => {
  socketState.textContent = linkText(link);
  socketState.dataset.state = link.state;
  socketState.classList.toggle("down", link.state === "down" || link.state === "full");
});

function linkText(link: LinkState): string {
  const retry = "retryInMs" in link ? `, retrying in ${Math.round(link.retryInMs / 1000)} s` : "";
  switch (link.state) {
    case "open":
      return "live ●";
    case "connecting":
      return "live: connecting";
    case "down":
      return `live: disconnected${retry}`;
    case "full":
      return `live: server full (${link.reason || "too many live clients"})${retry}`;
  }
}

/** E-stop through the API no view owns, so that leaving a view never aborts it. */
async function emergencyStop(): Promise<void> {
  const rig = await ctx.errors.guard("Emergency stop", api.estop);
  if (rig) ctx.rig.set(rig);
}

// In the capture phase on the window: no view or field handles the key before it.
window.addEventListener(
  "keydown",
  (event) => {
    if (event.key !== ESTOP_KEY || event.repeat || !session.state.signedIn) return;
    event.preventDefault();
    void emergencyStop();
  },
  { capture: true },
);

const access = new AccessGuard(viewRoot);
let router: Router | null = null;
session.subscribe((state) => {
  access.setRole(state.signedIn ? state.role : null);
  if (!state.signedIn) {
    router?.leave();
    live.stop();
    ctx.rig.stop();
    viewRoot.hidden = true;
    for (const element of signedInOnly) element.hidden = true;
    role.textContent = "";
    signOut.hidden = true;
    signInBox.show(state.message);
    return;
  }
  signInBox.hide();
  ctx.errors.clear();
  role.textContent = state.role;
  role.dataset.role = state.role;
  signOut.hidden = !state.cookie;
  viewRoot.hidden = false;
  for (const element of signedInOnly) element.hidden = false;
  live.start();
  ctx.rig.start();
  router ??= startRouter([...routes, ...pages], viewRoot, ctx, (name) => {
    for (const link of links) link.classList.toggle("active", link.dataset.testid === `nav-${name}`);
  });
  router.show();
});
void session.start();
