-- polymorphd on PostgreSQL, schema version 1: records, the job queue, stream frames, blobs.
-- Applied by server/pg_schema.cpp in one transaction (see there); never edit a released
-- migration: add NNN_next.sql.

CREATE TABLE meshes (
  id          text PRIMARY KEY,
  seq         bigserial NOT NULL,
  name        bytea NOT NULL,            -- as uploaded (any bytes)
  format      text NOT NULL,
  sha256      text NOT NULL,
  bytes       bigint NOT NULL,
  created_at  text NOT NULL,
  info        text NOT NULL              -- JSON
);
CREATE INDEX meshes_by_seq ON meshes (seq);

-- One row per job; the queue is the rows in state 'queued'. A worker claims one with
-- FOR UPDATE SKIP LOCKED (state running, owner, attempt + 1, lease_until) and renews the lease
-- while it runs; every write of a worker is fenced on (id, attempt, state = 'running').
CREATE TABLE jobs (
  id                text PRIMARY KEY,
  seq               bigserial NOT NULL,
  mesh_a            text NOT NULL REFERENCES meshes (id),
  mesh_b            text NOT NULL REFERENCES meshes (id),
  features          text NOT NULL,       -- JSON
  client            text NOT NULL,
  state             text NOT NULL CHECK (state IN ('queued', 'running', 'done', 'failed', 'canceled')),
  stage             text NOT NULL DEFAULT '',
  progress          double precision NOT NULL DEFAULT 0,
  attempt           integer NOT NULL DEFAULT 0,
  revision          integer NOT NULL DEFAULT 0,
  patches_total     integer NOT NULL DEFAULT -1,
  patches_done      integer NOT NULL DEFAULT 0,
  stats             text NOT NULL DEFAULT 'null',   -- JSON
  error             text NOT NULL DEFAULT 'null',   -- JSON
  created_at        text NOT NULL,
  updated_at        text NOT NULL,
  owner             text,                -- node id of the running attempt (and of the last one)
  lease_until       timestamptz,         -- running: the owner must renew before this
  run_after         timestamptz NOT NULL DEFAULT now(),  -- queued: not claimed before (backoff)
  cancel_requested  boolean NOT NULL DEFAULT false,
  frame_seq         bigint NOT NULL DEFAULT 0            -- last frames.seq of this job
);
CREATE INDEX jobs_by_seq ON jobs (seq);
CREATE INDEX jobs_queued ON jobs (seq) WHERE state = 'queued';
CREATE INDEX jobs_running ON jobs (lease_until) WHERE state = 'running';
CREATE INDEX jobs_active_by_client ON jobs (client) WHERE state IN ('queued', 'running');

-- One result per (job, revision): a late worker whose lease was taken cannot add a second one.
CREATE TABLE revisions (
  job_id        text NOT NULL REFERENCES jobs (id),
  revision      integer NOT NULL CHECK (revision >= 1),
  glb_sha256    text NOT NULL,
  drc_sha256    text NOT NULL,
  trajectories  text NOT NULL,           -- JSON
  created_at    text NOT NULL,
  PRIMARY KEY (job_id, revision)
);

-- Stream frames: previews of a running attempt (revision 0) and the frames of each result
-- revision, in the order they were written (seq, from jobs.frame_seq under the job's row lock,
-- so commits and seq agree). NOTIFY polymorph_frames {job, revision, seq} follows each write.
CREATE TABLE frames (
  job_id    text NOT NULL REFERENCES jobs (id),
  seq       bigint NOT NULL,
  attempt   integer NOT NULL,
  revision  integer NOT NULL,
  patch     integer NOT NULL,            -- the frame's first patch
  patches   text NOT NULL,               -- JSON array of its patches
  sha256    text NOT NULL,               -- blob of the binary frame (envelope + payload)
  PRIMARY KEY (job_id, seq)
);
CREATE INDEX frames_by_revision ON frames (job_id, revision, patch);

-- Content-addressed blobs in 1 MiB chunks; a blob exists once its `blobs` row does (written
-- in the same transaction as its chunks).
CREATE TABLE blobs (
  sha256      text PRIMARY KEY,
  bytes       bigint NOT NULL,
  chunks      integer NOT NULL,
  created_at  timestamptz NOT NULL DEFAULT now()
);
CREATE TABLE blob_chunks (
  sha256  text NOT NULL,
  idx     integer NOT NULL,
  data    bytea NOT NULL,
  PRIMARY KEY (sha256, idx)
);
-- Draco and glb bytes hardly compress: store chunks out of line without trying.
ALTER TABLE blob_chunks ALTER COLUMN data SET STORAGE EXTERNAL;

-- One row, locked by every submit: the per-client limit and the queue bound are counted
-- across nodes without two submits racing past them.
CREATE TABLE submit_guard (id integer PRIMARY KEY);
INSERT INTO submit_guard VALUES (1);
