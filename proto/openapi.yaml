openapi: 3.1.0
info:
  title: polymorphd
  version: 0.1.0
  summary: Morphing service for two closed triangle meshes of different connectivity.
  description: |
    REST under `/api/v1`, a WebSocket stream per job, health and metrics.
    Every error answer has the body `{"error": {"code", "message", "details"}}` (schemas/error.schema.json);
    `code` is the engine's snake_case error code and `message` names the element at fault.
    When polymorphd runs with `--token T`, every `/api` route needs `Authorization: Bearer T`
    (401 `unauthorized` otherwise); `/healthz`, `/metrics` and the static client do not.
    Ids are random 128-bit numbers written as 32 lowercase hex digits.
    Geometry work runs on a bounded worker pool: when its queue is full the answer is
    503 `overloaded` with a `Retry-After` header (seconds).
    Several nodes may share one PostgreSQL database (polymorphd `--database`); every route then
    behaves the same on every node, and while the database cannot be reached any `/api` route
    (and a stream upgrade) answers 503 `unavailable` with a `Retry-After` header; `/healthz`
    and `/metrics` keep answering. A node started with `--role worker` answers only `/healthz`
    and `/metrics` (404 `not_found` elsewhere).
    Status codes used everywhere: 400 bad request (parse_error, invalid_argument, invalid_features, ...),
    401 unauthorized, 404 not_found, 405 method_not_allowed (with `Allow`), 409 conflict,
    413 limit_exceeded (body, faces), 415 unsupported_format, 422 well-formed input that cannot be
    morphed (open_boundary, not_homeomorphic, patch_not_disk, ...), 429 limit_exceeded (jobs per
    client), 500 internal, 503 overloaded or unavailable, 408/504 timeout.
    A JSON body nested deeper than 64 levels is refused with 400 `invalid_argument`
    (`details.limit = "json_depth"`). Bytes that are not UTF-8 in names or paths come back as U+FFFD.
servers:
  - url: http://127.0.0.1:8080
security:
  - {}
  - bearer: []
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    MeshId:
      name: id
      in: path
      required: true
      schema: { $ref: './schemas/mesh.schema.json#/$defs/Id' }
    JobId:
      name: id
      in: path
      required: true
      schema: { $ref: './schemas/mesh.schema.json#/$defs/Id' }
    Revision:
      name: revision
      in: query
      required: false
      description: result revision (default the newest)
      schema: { type: integer, minimum: 1 }
  responses:
    Error:
      description: error
      content:
        application/json:
          schema: { $ref: './schemas/error.schema.json' }
    Overloaded:
      description: worker queue full (`overloaded`) or the database unreachable (`unavailable`); retry after the given seconds
      headers:
        Retry-After:
          schema: { type: integer, minimum: 1 }
      content:
        application/json:
          schema: { $ref: './schemas/error.schema.json' }
paths:
  /api/v1/meshes:
    get:
      summary: List stored meshes (newest first)
      responses:
        '200':
          description: meshes
          content:
            application/json:
              schema: { $ref: './schemas/mesh-list.schema.json' }
        '401': { $ref: '#/components/responses/Error' }
    post:
      summary: Upload a mesh
      description: |
        The body is the file itself: `.glb`, `.gltf` (buffers and images only as `data:` URIs;
        any other URI is refused with 400 `external_uri`), OBJ, PLY or OFF. The format comes from
        the `format` parameter, else the Content-Type (`model/gltf-binary`, `model/gltf+json`,
        `model/obj`, `application/x-ply` or `model/x-ply`, `model/x-off` or `application/x-off`), else it is
        sniffed from the bytes (`application/octet-stream`, `text/plain` or no Content-Type).
        The mesh is loaded and welded at once; a mesh that cannot be read or is not usable for
        morphing (open, non-manifold, several components) is refused with its engine error.
        Uploading the same bytes twice gives two mesh records sharing one blob.
      parameters:
        - name: format
          in: query
          required: false
          schema: { enum: [obj, off, ply, glb, gltf] }
        - name: name
          in: query
          required: false
          description: display name (default "mesh")
          schema: { type: string, maxLength: 200 }
      requestBody:
        required: true
        content:
          model/gltf-binary: { schema: { type: string, contentMediaType: model/gltf-binary } }
          model/gltf+json: { schema: { type: string } }
          model/obj: { schema: { type: string } }
          application/x-ply: { schema: { type: string } }
          model/x-off: { schema: { type: string } }
          application/octet-stream: { schema: { type: string } }
      responses:
        '201':
          description: stored
          headers:
            Location: { schema: { type: string } }
          content:
            application/json:
              schema: { $ref: './schemas/mesh.schema.json' }
        '400': { $ref: '#/components/responses/Error' }
        '401': { $ref: '#/components/responses/Error' }
        '413': { $ref: '#/components/responses/Error' }
        '415': { $ref: '#/components/responses/Error' }
        '422': { $ref: '#/components/responses/Error' }
        '503': { $ref: '#/components/responses/Overloaded' }
  /api/v1/meshes/{id}:
    parameters: [ { $ref: '#/components/parameters/MeshId' } ]
    get:
      summary: Mesh record and info
      responses:
        '200':
          description: mesh
          content:
            application/json:
              schema: { $ref: './schemas/mesh.schema.json' }
        '404': { $ref: '#/components/responses/Error' }
  /api/v1/meshes/{id}/geometry:
    parameters: [ { $ref: '#/components/parameters/MeshId' } ]
    get:
      summary: Welded mesh for display (Draco-compressed glb)
      description: |
        glTF 2.0 binary with one triangle primitive compressed with KHR_draco_mesh_compression
        (extension required). Attributes: POSITION and `_VERTEX_ID` (SCALAR float, exact integers):
        the welded vertex id the engine uses, so a picked vertex maps to the id in feature files
        and path requests. One glTF vertex per welded vertex (no seams). Cached per mesh.
      responses:
        '200':
          description: glb
          content:
            model/gltf-binary: { schema: { type: string } }
        '404': { $ref: '#/components/responses/Error' }
        '503': { $ref: '#/components/responses/Overloaded' }
  /api/v1/meshes/{id}/path:
    parameters: [ { $ref: '#/components/parameters/MeshId' } ]
    post:
      summary: Shortest edge path between two vertices (chain preview)
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: './schemas/path-request.schema.json' }
      responses:
        '200':
          description: path
          content:
            application/json:
              schema: { $ref: './schemas/path.schema.json' }
        '400': { $ref: '#/components/responses/Error' }
        '404': { $ref: '#/components/responses/Error' }
        '422': { $ref: '#/components/responses/Error' }
  /api/v1/jobs:
    get:
      summary: List jobs (newest first)
      responses:
        '200':
          description: jobs
          content:
            application/json:
              schema: { $ref: './schemas/job-list.schema.json' }
    post:
      summary: Submit a morph job
      description: |
        Checks the body, that both meshes exist and that the feature file parses against both
        meshes, then queues the job (202). With `dry_run: true` it behaves as POST /api/v1/jobs/decompose.
        A client (by remote address) may have at most `--max-jobs-per-client` jobs queued or
        running: more gives 429 `limit_exceeded`.
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: './schemas/job-request.schema.json' }
      responses:
        '202':
          description: queued
          headers:
            Location: { schema: { type: string } }
          content:
            application/json:
              schema: { $ref: './schemas/job.schema.json' }
        '200':
          description: dry run; the decomposition
          content:
            application/json:
              schema: { $ref: './schemas/decomposition.schema.json' }
        '400': { $ref: '#/components/responses/Error' }
        '404': { $ref: '#/components/responses/Error' }
        '422': { $ref: '#/components/responses/Error' }
        '429': { $ref: '#/components/responses/Error' }
        '503': { $ref: '#/components/responses/Overloaded' }
  /api/v1/jobs/decompose:
    post:
      summary: Route the net and cut patches only (synchronous)
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: './schemas/job-request.schema.json' }
      responses:
        '200':
          description: decomposition
          content:
            application/json:
              schema: { $ref: './schemas/decomposition.schema.json' }
        '400': { $ref: '#/components/responses/Error' }
        '404': { $ref: '#/components/responses/Error' }
        '422': { $ref: '#/components/responses/Error' }
        '503': { $ref: '#/components/responses/Overloaded' }
  /api/v1/jobs/suggest:
    post:
      summary: Propose more feature pairs from the picked ones (synchronous)
      description: |
        What `polymorph suggest` does, with the same answer: aligns B to A from the picked pairs
        (>= 3: their similarity; fewer, none included: principal-axes starts refined by ICP),
        warps A onto B and proposes `count` pairs spread over A, each partner the closest point
        of the warped A on B, snapped to vertices, with a confidence in [0, 1]. The answer is the
        request's feature file with the pairs appended to `features`, plus `suggestions` and
        `alignment`; the page shows the suggestions as ghosts the person accepts, moves or drops.
        400 `invalid_features` names the feature at fault (`features[3].b`), 400
        `invalid_argument` names the field (`count`).
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: './schemas/suggest-request.schema.json' }
      responses:
        '200':
          description: the feature file with the suggested pairs
          content:
            application/json:
              schema: { $ref: './schemas/suggest.schema.json' }
        '400': { $ref: '#/components/responses/Error' }
        '404': { $ref: '#/components/responses/Error' }
        '503': { $ref: '#/components/responses/Overloaded' }
  /api/v1/jobs/{id}:
    parameters: [ { $ref: '#/components/parameters/JobId' } ]
    get:
      summary: Job state, stage, progress, stats, error
      responses:
        '200':
          description: job
          content:
            application/json:
              schema: { $ref: './schemas/job.schema.json' }
        '404': { $ref: '#/components/responses/Error' }
    delete:
      summary: Cancel a queued or running job
      description: A queued job is canceled at once; a running one at the engine's next stage or patch boundary (the answer then still says `running`; follow GET or the stream). 409 `conflict` when the job has already ended.
      responses:
        '202':
          description: cancel requested
          content:
            application/json:
              schema: { $ref: './schemas/job.schema.json' }
        '404': { $ref: '#/components/responses/Error' }
        '409': { $ref: '#/components/responses/Error' }
  /api/v1/jobs/{id}/result.glb:
    parameters: [ { $ref: '#/components/parameters/JobId' }, { $ref: '#/components/parameters/Revision' } ]
    get:
      summary: The morph as glTF 2.0 binary (merged mesh at A plus morph targets and animation)
      responses:
        '200':
          description: glb
          headers:
            ETag: { schema: { type: string } }
          content:
            model/gltf-binary: { schema: { type: string } }
        '404': { $ref: '#/components/responses/Error' }
        '409': { $ref: '#/components/responses/Error' }
  /api/v1/jobs/{id}/result.drc:
    parameters: [ { $ref: '#/components/parameters/JobId' }, { $ref: '#/components/parameters/Revision' } ]
    get:
      summary: Every Draco frame of the revision, concatenated in patch order
      description: The final binary stream frames of proto/stream-frames.md (envelope + Draco payload), back to back; a frame holds one patch or a batch of small consecutive patches (`--stream-batch-points`), each point tagged with `patch_id`.
      responses:
        '200':
          description: frames
          content:
            application/octet-stream: { schema: { type: string } }
        '404': { $ref: '#/components/responses/Error' }
        '409': { $ref: '#/components/responses/Error' }
  /api/v1/jobs/{id}/trajectories:
    parameters: [ { $ref: '#/components/parameters/JobId' } ]
    put:
      summary: New tangents/timing; recomputes trajectories only and makes a new revision
      description: |
        The new revision's frames (result.drc) are sent to the job's open `follow=true` streams
        before this answers (proto/stream-frames.md, "Follow streams").
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: './schemas/trajectories-request.schema.json' }
      responses:
        '200':
          description: the job with its new revision
          content:
            application/json:
              schema: { $ref: './schemas/job.schema.json' }
        '400': { $ref: '#/components/responses/Error' }
        '404': { $ref: '#/components/responses/Error' }
        '409': { $ref: '#/components/responses/Error' }
        '503': { $ref: '#/components/responses/Overloaded' }
  /api/v1/jobs/{id}/stream:
    parameters: [ { $ref: '#/components/parameters/JobId' } ]
    get:
      parameters:
        - name: follow
          in: query
          required: false
          description: |
            `true` (or `1`): keep the socket open after `done`; every later revision of the job
            (a trajectory update) is sent on it as its `patch` events and frames, then a
            `revision` event (proto/stream-frames.md, "Follow streams"). `false`/`0`/absent: the
            socket closes after the final event. Other values: 400 `invalid_argument`.
          schema: { type: string, enum: ['true', 'false', '1', '0'] }
      summary: WebSocket (Upgrade) with JSON progress events and binary Draco patch frames
      description: |
        Text messages are schemas/stream-event.schema.json; binary messages are the frames of
        proto/stream-frames.md, each right after its `patch` event (whose `patches` names every
        patch of a batched frame). Small finished patches are batched (`--stream-batch-points`,
        default 4096 points, the rule of `polymorph morph --draco`); a batch that closes while the
        overlay runs is sent at once as a preview (revision 0) and replaced by its final frame
        (revision 1) when the job ends; the batches pending then are sent once, final. A client
        that connects late gets the frames sent so far first (of a finished job: the final ones). Browsers cannot set headers on a WebSocket, so with `--token`
        the token may also be given as the query parameter `access_token`.
        The server closes the socket after the final event (1000; a `follow=true` stream of a done
        job stays open for revisions until the client closes it), after `--ws-idle-timeout` seconds
        without traffic from the client (pings count), with 1009 when the client sends a message
        over 64 KiB, and with 1008 (policy violation, reason "send queue over N bytes: client too
        slow") when more than `--ws-queue-limit` bytes (default 64 MiB) wait to be sent to it.
      responses:
        '101': { description: switching protocols }
        '400': { $ref: '#/components/responses/Error' }
        '404': { $ref: '#/components/responses/Error' }
  /healthz:
    get:
      summary: Liveness
      security: [ {} ]
      responses:
        '200':
          description: ok
          content:
            application/json:
              schema: { $ref: './schemas/health.schema.json' }
  /metrics:
    get:
      summary: Prometheus text exposition
      security: [ {} ]
      description: |
        polymorphd_requests_total{method,status}, polymorphd_request_duration_ms_sum/count,
        polymorphd_jobs{state}, polymorphd_queue_depth, polymorphd_queue_capacity,
        polymorphd_stage_duration_ms_sum{stage}, polymorphd_stage_duration_ms_count{stage},
        polymorphd_ws_connections.
      responses:
        '200':
          description: metrics
          content:
            text/plain: { schema: { type: string } }
  /:
    get:
      summary: The web client (web_client/dist); unknown non-API paths fall back to index.html
      security: [ {} ]
      responses:
        '200': { description: static file }
        '404': { $ref: '#/components/responses/Error' }
