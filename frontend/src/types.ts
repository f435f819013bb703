/**
 * The API's shapes, named for the UI. Each is what the openapi-fetch client returns for a route of the
 * generated api-schema.d.ts (`make api-types`, from the server's /openapi.json), so a changed route fails
 * the typecheck instead of drifting. (openapi-fetch reads tuples such as `ball` as plain arrays.)
 */
import type { ClientPathsWithMethod, MethodResponse } from "openapi-fetch";
import type { ApiClient } from "./api";
import type { components, paths } from "./api-schema";

type Get<Path extends ClientPathsWithMethod<ApiClient, "get">> = MethodResponse<ApiClient, "get", Path>;
type JsonBody<Operation> = Operation extends { requestBody: { content: { "application/json": infer B } } }
  ? B
  : never;

export type Role = Get<"/api/session">["role"];
export type Rig = Get<"/api/rig">;
export type Mode = Rig["mode"];
export type RigListing = Get<"/api/rigs">[number];
export type Detection = NonNullable<Rig["last_detection"]>;
export type Run = Get<"/api/runs/{run_id}">;
export type RunsPage = Get<"/api/runs">;
export type Transition = Get<"/api/runs/{run_id}/transitions">["items"][number];
export type Frame = Get<"/api/runs/{run_id}/frames">["items"][number];
export type ActionName = Transition["action"];
export type Model = Get<"/api/models/{model_id}">;
export type ModelsPage = Get<"/api/models">;
export type SeedFit = Model["per_seed"][number];
export type Policy = Get<"/api/policies">["items"][number];
export type VisionThresholds = Get<"/api/vision/thresholds">;
export type FitJob = Get<"/api/models/jobs/{job_id}">;
export type Regions = Get<"/api/models/{model_id}/regions">;
export type RegionsQuery = paths["/api/models/{model_id}/regions"]["get"]["parameters"]["query"];
/** How GET /api/datasets lays the runs out: for `gyre import`, or as a LeRobot dataset (docs/lerobot.md). */
export type DatasetLayout = NonNullable<paths["/api/datasets"]["get"]["parameters"]["query"]["layout"]>;
export type FeatureColumn = RegionsQuery["y"];
export type Experiment = Get<"/api/experiments/{experiment_id}">;
export type ExperimentSummary = Get<"/api/experiments">["items"][number];

export type ExplorationRequest = JsonBody<paths["/api/runs/exploration"]["post"]>;
export type EvaluationRequest = JsonBody<paths["/api/runs/evaluation"]["post"]>;
export type FitRequest = JsonBody<paths["/api/models"]["post"]>;
export type FeatureName = NonNullable<FitRequest["features"]>[number];
export type PolicyRequest = JsonBody<paths["/api/policies"]["post"]>;
export type ExperimentRequest = JsonBody<paths["/api/experiments"]["post"]>;

// The live WebSocket's messages (WS /api/live), from the schema's LiveMessage component.
type Schemas = components["schemas"];
export type FrameMessage = Schemas["FrameMessage"];
export type RevolutionMessage = Schemas["RevolutionMessage"];
export type RunMessage = Schemas["RunMessage"];
export type FitMessage = Schemas["FitMessage"];
export type LiveMessage = Schemas["LiveMessage"];
