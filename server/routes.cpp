#include "routes.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine_bridge.h"
#include "mesh_tools.h"
#include "polymorph/io/load.h"
#include "util.h"

#ifndef POLYMORPH_SOURCE_DIR
#define POLYMORPH_SOURCE_DIR "."
#endif

namespace polymorph::server {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kServerName = "polymorphd/0.1.0";

HttpResponse make_response(const HttpRequest& req, http::status status, std::string body, const std::string& type) {
  HttpResponse res{status, req.version()};
  res.set(http::field::server, kServerName);
  res.set(http::field::content_type, type);
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

HttpResponse json_response(const HttpRequest& req, http::status status, const json& body) {
  // Strings that came from the request (names, paths) may hold invalid UTF-8: every dump in
  // the server replaces such bytes (U+FFFD) instead of throwing.
  auto res = make_response(req, status, body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), "application/json");
  res.set(http::field::cache_control, "no-store");
  return res;
}

template <class E>
HttpResponse error_for(const HttpRequest& req, const E& e) {
  return error_response(req.version(), req.keep_alive(), e);
}

[[noreturn]] void not_found(const std::string& what, const std::string& id) {
  throw ServiceError(ServiceCode::kNotFound, what + " " + id + " not found", {{what, id}});
}

/// Splits "/a/b/c?x=1&y=2" into segments and query parameters (percent-decoded).
struct Target {
  std::vector<std::string> segs;
  std::map<std::string, std::string> query;
  std::string path;
};

std::string percent_decode(std::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16)));
      i += 2;
    } else if (s[i] == '+') {
      out.push_back(' ');
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

Target parse_target(std::string_view t) {
  Target out;
  auto q = t.find('?');
  std::string_view path = t.substr(0, q);
  out.path = std::string(path);
  size_t i = 0;
  while (i < path.size()) {
    while (i < path.size() && path[i] == '/') ++i;
    size_t j = path.find('/', i);
    if (j == std::string_view::npos) j = path.size();
    if (j > i) out.segs.push_back(percent_decode(path.substr(i, j - i)));
    i = j;
  }
  if (q != std::string_view::npos) {
    std::string_view qs = t.substr(q + 1);
    size_t k = 0;
    while (k <= qs.size()) {
      size_t amp = qs.find('&', k);
      if (amp == std::string_view::npos) amp = qs.size();
      std::string_view kv = qs.substr(k, amp - k);
      if (!kv.empty()) {
        auto eq = kv.find('=');
        out.query[percent_decode(kv.substr(0, eq))] = eq == std::string_view::npos ? "" : percent_decode(kv.substr(eq + 1));
      }
      k = amp + 1;
    }
  }
  return out;
}

void require_method(const HttpRequest& req, std::initializer_list<http::verb> allowed) {
  for (http::verb v : allowed)
    if (req.method() == v) return;
  std::string allow;
  for (http::verb v : allowed) allow += (allow.empty() ? "" : ", ") + std::string(http::to_string(v));
  throw ServiceError(ServiceCode::kMethodNotAllowed,
              std::string(req.method_string()) + " is not allowed on " + std::string(req.target()) + " (allowed: " + allow + ")",
              {{"allow", allow}});
}

constexpr int kMaxJsonDepth = 64;

/// Nesting depth of a JSON text (brackets outside strings); copying and dumping a json is
/// recursive, so a body nested a million levels deep would overflow the stack.
int json_depth(std::string_view text) {
  int depth = 0, max_depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      max_depth = std::max(max_depth, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return max_depth;
}

json parse_json_body(const HttpRequest& req) {
  if (json_depth(req.body()) > kMaxJsonDepth)
    throw Error(ErrorCode::kInvalidArgument, "the request body nests deeper than " + std::to_string(kMaxJsonDepth) + " levels",
                {{"limit", "json_depth"}, {"max", kMaxJsonDepth}});
  json body = json::parse(req.body(), nullptr, false);
  if (body.is_discarded()) throw Error(ErrorCode::kParseError, "the request body is not valid JSON");
  if (!body.is_object()) throw Error(ErrorCode::kInvalidArgument, "the request body must be a JSON object");
  return body;
}

void check_token(App& app, const HttpRequest& req, const Target& t) {
  if (app.cfg.token.empty()) return;
  std::string given;
  auto it = req.find(http::field::authorization);
  if (it != req.end()) {
    std::string_view v = it->value();
    if (v.size() > 7 && (v.substr(0, 7) == "Bearer " || v.substr(0, 7) == "bearer ")) given = std::string(v.substr(7));
  } else if (auto q = t.query.find("access_token"); q != t.query.end()) {
    given = q->second;
  }
  // Compare in time independent of where they differ.
  const std::string& want = app.cfg.token;
  unsigned diff = given.size() == want.size() ? 0u : 1u;
  for (size_t i = 0; i < want.size(); ++i) diff |= static_cast<unsigned>(want[i] ^ (i < given.size() ? given[i] : 0));
  if (diff != 0)
    throw ServiceError(ServiceCode::kUnauthorized, given.empty() ? "this server needs \"Authorization: Bearer <token>\" on /api routes"
                                                        : "the bearer token is wrong");
}

json mesh_json(const MeshRecord& m) {
  json j = m.info;
  j["id"] = m.id;
  j["name"] = m.name;
  j["format"] = m.format;
  j["bytes"] = m.bytes;
  j["sha256"] = m.sha256;
  j["created_at"] = m.created_at;
  const std::string self = "/api/v1/meshes/" + m.id;
  j["links"] = {{"self", self}, {"geometry", self + "/geometry"}, {"path", self + "/path"}};
  return j;
}

std::string format_from_content_type(const HttpRequest& req) {
  auto it = req.find(http::field::content_type);
  if (it == req.end()) return "";
  std::string ct(it->value());
  ct = ct.substr(0, ct.find(';'));
  std::transform(ct.begin(), ct.end(), ct.begin(), [](unsigned char c) { return std::tolower(c); });
  while (!ct.empty() && ct.back() == ' ') ct.pop_back();
  if (ct == "model/gltf-binary") return "glb";
  if (ct == "model/gltf+json") return "gltf";
  if (ct == "model/obj" || ct == "text/x-obj" || ct == "application/x-tgif") return "obj";
  if (ct == "application/x-ply" || ct == "model/x-ply" || ct == "application/ply" || ct == "text/x-ply") return "ply";
  if (ct == "model/x-off" || ct == "application/x-off" || ct == "text/x-off" || ct == "model/off") return "off";
  // curl sends form-urlencoded by default for --data-binary: sniff those too.
  if (ct == "application/octet-stream" || ct == "text/plain" || ct == "application/x-www-form-urlencoded" || ct.empty()) return "";
  throw Error(ErrorCode::kUnsupportedFormat,
              "content type '" + ct + "' is not a mesh format (use model/gltf-binary, model/gltf+json, model/obj, application/x-ply, model/x-off or application/octet-stream)",
              {{"content_type", ct}});
}

/// The uploaded bytes as a mesh ready for morphing: read, the face limit (before welding), weld,
/// then NaN coordinates, degenerate faces, non-manifold or open input refused as the first
/// problem, with its code, named after the upload (`opt.label`).
io::LoadedMesh load_upload(const std::string& bytes, const io::LoadOptions& opt) {
  try {
    return io::load_for_morphing(bytes, opt);
  } catch (const Error& e) {
    const json& d = e.details();
    if (e.code() != ErrorCode::kLimitExceeded || !d.is_object() || d.value("limit", "") != "faces") throw;
    throw Error(ErrorCode::kLimitExceeded,
                opt.label + " has " + std::to_string(d.value("faces", size_t{0})) + " faces; this server takes at most " +
                    std::to_string(opt.max_faces),
                d);
  }
}

// --- handlers (each may throw Error) ---

Reply upload_mesh(App& app, const HttpRequest& req, const Target& t) {
  std::string format;
  if (auto it = t.query.find("format"); it != t.query.end())
    format = std::string(io::format_name(io::format_from_name(it->second)));
  else
    format = format_from_content_type(req);
  std::string name = "mesh";
  if (auto it = t.query.find("name"); it != t.query.end() && !it->second.empty()) name = it->second.substr(0, 200);
  if (req.body().empty()) throw Error(ErrorCode::kEmptyMesh, "the request body is empty; send the mesh file as the body");
  return {std::nullopt, [&app, req, format, name]() -> HttpResponse {
            const std::string& bytes = req.body();
            io::LoadOptions opt;
            opt.format = format.empty() ? io::sniff_format(bytes) : io::format_from_name(format);
            opt.max_faces = app.cfg.max_faces;
            opt.label = name;
            auto entry = std::make_shared<MeshEntry>();
            entry->loaded = load_upload(bytes, opt);
            json info = mesh_info(entry->loaded);
            require_morphable(info, name);
            MeshRecord& m = entry->record;
            m.id = random_id();
            m.name = name;
            m.format = std::string(io::format_name(opt.format));
            m.bytes = static_cast<int64_t>(bytes.size());
            m.sha256 = app.store->put_blob(bytes);
            m.created_at = now_rfc3339();
            m.info = info;
            app.store->put_mesh(m);
            app.meshes.put(entry);
            auto res = json_response(req, http::status::created, mesh_json(m));
            res.set(http::field::location, "/api/v1/meshes/" + m.id);
            return res;
          }};
}

Reply mesh_geometry(App& app, const HttpRequest& req, const std::string& id) {
  if (!app.store->get_mesh(id)) not_found("mesh", id);
  return {std::nullopt, [&app, req, id]() -> HttpResponse {
            auto e = app.meshes.get(id);
            std::string glb;
            {
              std::lock_guard<std::mutex> lock(e->mu);
              if (e->geometry.empty()) e->geometry = geometry_glb(e->loaded.mesh);
              glb = e->geometry;
            }
            auto res = make_response(req, http::status::ok, std::move(glb), "model/gltf-binary");
            res.set(http::field::cache_control, "public, max-age=31536000, immutable");
            return res;
          }};
}

Reply mesh_path(App& app, const HttpRequest& req, const std::string& id) {
  json body = parse_json_body(req);
  for (auto it = body.begin(); it != body.end(); ++it)
    if (it.key() != "from" && it.key() != "to")
      throw Error(ErrorCode::kInvalidArgument, "unknown field '" + it.key() + "' (expected from, to)", {{"field", it.key()}});
  for (const char* k : {"from", "to"})
    if (!body.contains(k) || !body[k].is_number_integer() || body[k].get<long long>() < 0)
      throw Error(ErrorCode::kInvalidArgument, std::string("field '") + k + "' must be a vertex id (integer >= 0)", {{"field", k}});
  if (!app.store->get_mesh(id)) not_found("mesh", id);
  const long long from = body["from"].get<long long>(), to = body["to"].get<long long>();
  return {std::nullopt, [&app, req, id, from, to]() -> HttpResponse {
            const double t0 = steady_ms();
            auto e = app.meshes.get(id);
            const long long n = static_cast<long long>(e->loaded.mesh.n_vertices());
            for (auto [k, v] : {std::pair{"from", from}, std::pair{"to", to}})
              if (v >= n)
                throw Error(ErrorCode::kIndexOutOfRange,
                            std::string(k) + " vertex " + std::to_string(v) + " is out of range (mesh " + id + " has " +
                                std::to_string(n) + " vertices)",
                            {{"field", k}, {"vertices", n}});
            std::shared_ptr<MeshEngineState> st;
            {
              std::lock_guard<std::mutex> lock(e->mu);
              if (!e->engine) e->engine = make_mesh_engine_state(e->loaded.mesh);
              st = e->engine;
            }
            PathAnswer p = shortest_path(*st, e->loaded.mesh, static_cast<int>(from), static_cast<int>(to));
            json pts = json::array();
            for (int v : p.vertices) {
              const Vec3& x = e->loaded.mesh.position(Vertex(v));
              pts.push_back({x.x(), x.y(), x.z()});
            }
            return json_response(req, http::status::ok,
                                 {{"vertices", p.vertices}, {"points", pts}, {"length", p.length}, {"ms", steady_ms() - t0}});
          }};
}

struct JobInput {
  std::string mesh_a, mesh_b;
  json features;
  bool dry_run = false;
};

JobInput parse_job_input(App& app, const HttpRequest& req) {
  json body = parse_json_body(req);
  for (auto it = body.begin(); it != body.end(); ++it)
    if (it.key() != "mesh_a" && it.key() != "mesh_b" && it.key() != "features" && it.key() != "dry_run" &&
        it.key() != "complete_net" && it.key() != "interpolation" && it.key() != "pose_scale" && it.key() != "keyframes")
      throw Error(ErrorCode::kInvalidArgument,
                  "unknown field '" + it.key() +
                      "' (expected mesh_a, mesh_b, features, dry_run, complete_net, interpolation, pose_scale, keyframes)",
                  {{"field", it.key()}});
  JobInput in;
  for (const char* k : {"mesh_a", "mesh_b"}) {
    if (!body.contains(k) || !body[k].is_string() || !is_id(body[k].get<std::string>()))
      throw Error(ErrorCode::kInvalidArgument, std::string("field '") + k + "' must be a mesh id (32 hex digits)", {{"field", k}});
    if (!app.store->get_mesh(body[k].get<std::string>())) not_found("mesh", body[k].get<std::string>());
  }
  in.mesh_a = body["mesh_a"];
  in.mesh_b = body["mesh_b"];
  if (!body.contains("features") || !body["features"].is_object())
    throw Error(ErrorCode::kInvalidFeatures, "field 'features' must be a feature file object (features.schema.json)",
                {{"field", "features"}});
  in.features = body["features"];
  if (body.contains("dry_run")) {
    if (!body["dry_run"].is_boolean()) throw Error(ErrorCode::kInvalidArgument, "field 'dry_run' must be true or false", {{"field", "dry_run"}});
    in.dry_run = body["dry_run"].get<bool>();
  }
  if (body.contains("complete_net")) {
    // Job-level switch for the feature file's options.complete_net (net completion).
    if (!body["complete_net"].is_boolean())
      throw Error(ErrorCode::kInvalidArgument, "field 'complete_net' must be true or false", {{"field", "complete_net"}});
    if (body["complete_net"].get<bool>()) in.features["options"]["complete_net"] = true;
  }
  // How vertices travel: job-level values of the feature file's options of the same names
  // (checked here so a bad value is a 400 naming the job field, before the job is queued).
  if (body.contains("interpolation")) {
    const json& v = body["interpolation"];
    if (!v.is_string() || (v != "linear" && v != "rigid" && v != "arap"))
      throw Error(ErrorCode::kInvalidArgument, "field 'interpolation' must be \"linear\", \"rigid\" or \"arap\"", {{"field", "interpolation"}});
    in.features["options"]["interpolation"] = v;
  }
  if (body.contains("pose_scale")) {
    if (!body["pose_scale"].is_boolean())
      throw Error(ErrorCode::kInvalidArgument, "field 'pose_scale' must be true or false", {{"field", "pose_scale"}});
    in.features["options"]["pose_scale"] = body["pose_scale"];
  }
  if (body.contains("keyframes")) {
    const json& v = body["keyframes"];
    const bool arap = in.features.contains("options") && in.features["options"].is_object() &&
                      in.features["options"].value("interpolation", "") == "arap";
    const long long most = arap ? 64 : 1000;
    if (!v.is_number_integer() || v.get<long long>() < 2 || v.get<long long>() > most)
      throw Error(ErrorCode::kInvalidArgument, "field 'keyframes' must be an integer in 2.." + std::to_string(most) + (arap ? " for arap" : ""),
                  {{"field", "keyframes"}});
    in.features["options"]["keyframes"] = v;
  }
  return in;
}

Reply run_decompose(App& app, const HttpRequest& req, JobInput in) {
  return {std::nullopt, [&app, req, in]() -> HttpResponse {
            const double t0 = steady_ms();
            auto a = app.meshes.get(in.mesh_a);
            auto b = app.meshes.get(in.mesh_b);
            json d = decompose(a->loaded.mesh, b->loaded.mesh, in.features);
            d["ms"] = steady_ms() - t0;
            return json_response(req, http::status::ok, d);
          }};
}

// POST /api/v1/jobs/suggest: {mesh_a, mesh_b, features, count} (suggest-request.schema.json).
Reply run_suggest(App& app, const HttpRequest& req) {
  json body = parse_json_body(req);
  for (auto it = body.begin(); it != body.end(); ++it)
    if (it.key() != "mesh_a" && it.key() != "mesh_b" && it.key() != "features" && it.key() != "count")
      throw Error(ErrorCode::kInvalidArgument, "unknown field '" + it.key() + "' (expected mesh_a, mesh_b, features, count)",
                  {{"field", it.key()}});
  for (const char* k : {"mesh_a", "mesh_b"}) {
    if (!body.contains(k) || !body[k].is_string() || !is_id(body[k].get<std::string>()))
      throw Error(ErrorCode::kInvalidArgument, std::string("field '") + k + "' must be a mesh id (32 hex digits)", {{"field", k}});
    if (!app.store->get_mesh(body[k].get<std::string>())) not_found("mesh", body[k].get<std::string>());
  }
  if (!body.contains("features") || !body["features"].is_object())
    throw Error(ErrorCode::kInvalidFeatures, "field 'features' must be a feature file object (features.schema.json)",
                {{"field", "features"}});
  int count = suggest_default_count();
  if (body.contains("count")) {
    const json& c = body["count"];
    if (!c.is_number_integer() || c.get<long long>() < 1 || c.get<long long>() > suggest_max_count())
      throw Error(ErrorCode::kInvalidArgument,
                  "field 'count' must be an integer 1.." + std::to_string(suggest_max_count()) + ", got " + c.dump(), {{"field", "count"}});
    count = static_cast<int>(c.get<long long>());
  }
  const std::string mesh_a = body["mesh_a"], mesh_b = body["mesh_b"];
  return {std::nullopt, [&app, req, mesh_a, mesh_b, features = body["features"], count]() -> HttpResponse {
            auto a = app.meshes.get(mesh_a);
            auto b = app.meshes.get(mesh_b);
            return json_response(req, http::status::ok, suggest(a->loaded.mesh, b->loaded.mesh, features, count, app.cfg.engine_threads));
          }};
}

Reply submit_job(App& app, const HttpRequest& req, const std::string& client) {
  JobInput in = parse_job_input(app, req);
  if (in.dry_run) return run_decompose(app, req, std::move(in));
  return {std::nullopt, [&app, req, in, client]() -> HttpResponse {
            auto a = app.meshes.get(in.mesh_a);
            auto b = app.meshes.get(in.mesh_b);
            check_features(a->loaded.mesh, b->loaded.mesh, in.features);
            JobRecord rec;
            rec.id = random_id();
            rec.mesh_a = in.mesh_a;
            rec.mesh_b = in.mesh_b;
            rec.features = in.features;
            rec.client = client;
            rec = app.jobs.submit(std::move(rec));
            auto res = json_response(req, http::status::accepted, job_json(rec));
            res.set(http::field::location, "/api/v1/jobs/" + rec.id);
            return res;
          }};
}

HttpResponse job_result(App& app, const HttpRequest& req, const Target& t, const std::string& id, bool glb) {
  auto rec = app.jobs.get(id);
  if (!rec) not_found("job", id);
  int revision = 0;
  if (auto it = t.query.find("revision"); it != t.query.end()) {
    char* end = nullptr;
    long r = std::strtol(it->second.c_str(), &end, 10);
    if (it->second.empty() || *end || r < 1)
      throw Error(ErrorCode::kInvalidArgument, "parameter 'revision' must be an integer >= 1", {{"field", "revision"}});
    revision = static_cast<int>(r);
  }
  if (rec->revision == 0)
    throw ServiceError(ServiceCode::kConflict, "job " + id + " has no result yet (state " + std::string(job_state_name(rec->state)) + ")",
                {{"job", id}, {"state", std::string(job_state_name(rec->state))}});
  auto r = app.store->get_revision(id, revision);
  if (!r) throw ServiceError(ServiceCode::kNotFound, "job " + id + " has no revision " + std::to_string(revision), {{"revision", revision}});
  const std::string& sha = glb ? r->glb_sha256 : r->drc_sha256;
  auto bytes = app.store->get_blob(sha);
  if (!bytes) throw Error(ErrorCode::kIoError, "blob " + sha + " of job " + id + " is missing from the store");
  auto res = make_response(req, http::status::ok, std::move(*bytes), glb ? "model/gltf-binary" : "application/octet-stream");
  res.set(http::field::etag, "\"" + sha + "\"");
  res.set(http::field::content_disposition,
          "attachment; filename=\"polymorph-" + id.substr(0, 8) + "-r" + std::to_string(r->revision) + (glb ? ".glb\"" : ".drc\""));
  return res;
}

Reply put_trajectories(App& app, const HttpRequest& req, const std::string& id) {
  json body = parse_json_body(req);
  for (auto it = body.begin(); it != body.end(); ++it)
    if (it.key() != "trajectories" && it.key() != "options")
      throw Error(ErrorCode::kInvalidArgument, "unknown field '" + it.key() + "' (expected trajectories, options)", {{"field", it.key()}});
  if (!body.contains("trajectories") || !body["trajectories"].is_array())
    throw Error(ErrorCode::kInvalidTrajectory, "field 'trajectories' must be an array", {{"field", "trajectories"}});
  if (body.contains("options") && !body["options"].is_object())
    throw Error(ErrorCode::kInvalidTrajectory, "field 'options' must be an object", {{"field", "options"}});
  auto rec = app.jobs.get(id);
  if (!rec) not_found("job", id);
  if (rec->state != JobState::kDone)
    throw ServiceError(ServiceCode::kConflict, "job " + id + " is " + std::string(job_state_name(rec->state)) + "; trajectories need a done job",
                {{"job", id}, {"state", std::string(job_state_name(rec->state))}});
  return {std::nullopt, [&app, req, id, body]() -> HttpResponse {
            return json_response(req, http::status::ok, job_json(app.jobs.update_trajectories(id, body)));
          }};
}

HttpResponse health(App& app, const HttpRequest& req) {
  return json_response(req, http::status::ok,
                       {{"status", "ok"},
                        {"version", "0.1.0"},
                        {"uptime_s", (steady_ms() - app.started_ms) / 1000.0},
                        {"workers", app.pool.threads()},
                        {"queue_depth", app.pool.depth()},
                        {"queue_capacity", app.pool.capacity()},
                        {"engine", engine_caps_json()}});
}

std::string mime_for(const fs::path& p) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"}, {".js", "text/javascript"}, {".mjs", "text/javascript"},
      {".css", "text/css"},                  {".json", "application/json"}, {".wasm", "application/wasm"},
      {".png", "image/png"},                 {".jpg", "image/jpeg"},     {".svg", "image/svg+xml"},
      {".ico", "image/x-icon"},              {".glb", "model/gltf-binary"}, {".txt", "text/plain"},
      {".map", "application/json"},          {".woff2", "font/woff2"}};
  auto it = types.find(p.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

fs::path static_root(const App& app) {
  if (!app.cfg.static_dir.empty()) return app.cfg.static_dir;
  return fs::path(POLYMORPH_SOURCE_DIR) / "web_client" / "dist";
}

HttpResponse static_file(App& app, const HttpRequest& req, const Target& t) {
  require_method(req, {http::verb::get, http::verb::head});
  fs::path root = static_root(app);
  std::error_code ec;
  fs::path canon_root = fs::weakly_canonical(root, ec);
  for (const auto& s : t.segs)
    if (s == ".." || s.find('\0') != std::string::npos || s.find('/') != std::string::npos)
      throw ServiceError(ServiceCode::kNotFound, "no file at " + t.path);
  fs::path p = canon_root;
  for (const auto& s : t.segs) p /= s;
  if (t.segs.empty() || fs::is_directory(p, ec)) p /= "index.html";
  // Client-side routes (no extension) fall back to the app's index.html.
  if (!fs::is_regular_file(p, ec) && !t.segs.empty() && fs::path(t.segs.back()).extension().empty())
    p = canon_root / "index.html";
  if (!fs::is_regular_file(p, ec))
    throw ServiceError(ServiceCode::kNotFound, fs::is_directory(canon_root, ec) ? "no file at " + t.path
                                                                       : "no web client here (build web_client: npm ci && npm run build)");
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  auto res = make_response(req, http::status::ok, ss.str(), mime_for(p));
  if (req.method() == http::verb::head) {
    auto n = res.body().size();
    res.body().clear();
    res.content_length(n);
  }
  return res;
}

Reply route(App& app, const HttpRequest& req, const std::string& client) {
  Target t = parse_target(req.target());
  const auto& s = t.segs;
  if (s.size() == 1 && s[0] == "healthz") {
    require_method(req, {http::verb::get});
    return {health(app, req), {}};
  }
  if (s.size() == 1 && s[0] == "metrics") {
    require_method(req, {http::verb::get});
    return {make_response(req, http::status::ok,
                          app.metrics.render(app.jobs.counts_by_state(), app.pool.depth(), app.pool.capacity(), app.jobs.waiting()),
                          "text/plain; version=0.0.4"),
            {}};
  }
  if (s.empty() || s[0] != "api") return {static_file(app, req, t), {}};

  check_token(app, req, t);
  if (s.size() < 3 || s[1] != "v1") throw ServiceError(ServiceCode::kNotFound, "no API route " + t.path + " (the API is under /api/v1)");
  const std::string& coll = s[2];
  if (coll == "meshes") {
    if (s.size() == 3) {
      require_method(req, {http::verb::get, http::verb::post});
      if (req.method() == http::verb::post) return upload_mesh(app, req, t);
      json list = json::array();
      for (const MeshRecord& m : app.store->list_meshes()) list.push_back(mesh_json(m));
      return {json_response(req, http::status::ok, {{"meshes", list}}), {}};
    }
    const std::string& id = s[3];
    if (!is_id(id)) not_found("mesh", id);
    if (s.size() == 4) {
      require_method(req, {http::verb::get});
      auto m = app.store->get_mesh(id);
      if (!m) not_found("mesh", id);
      return {json_response(req, http::status::ok, mesh_json(*m)), {}};
    }
    if (s.size() == 5 && s[4] == "geometry") {
      require_method(req, {http::verb::get});
      return mesh_geometry(app, req, id);
    }
    if (s.size() == 5 && s[4] == "path") {
      require_method(req, {http::verb::post});
      return mesh_path(app, req, id);
    }
  } else if (coll == "jobs") {
    if (s.size() == 3) {
      require_method(req, {http::verb::get, http::verb::post});
      if (req.method() == http::verb::post) return submit_job(app, req, client);
      json list = json::array();
      for (const JobRecord& j : app.store->list_jobs()) {
        auto live = app.jobs.get(j.id);
        list.push_back(job_json(live ? *live : j));
      }
      return {json_response(req, http::status::ok, {{"jobs", list}}), {}};
    }
    if (s.size() == 4 && s[3] == "decompose") {
      require_method(req, {http::verb::post});
      return run_decompose(app, req, parse_job_input(app, req));
    }
    if (s.size() == 4 && s[3] == "suggest") {
      require_method(req, {http::verb::post});
      return run_suggest(app, req);
    }
    const std::string& id = s[3];
    if (!is_id(id)) not_found("job", id);
    if (s.size() == 4) {
      require_method(req, {http::verb::get, http::verb::delete_});
      if (req.method() == http::verb::delete_) return {json_response(req, http::status::accepted, job_json(app.jobs.cancel(id))), {}};
      auto j = app.jobs.get(id);
      if (!j) not_found("job", id);
      return {json_response(req, http::status::ok, job_json(*j)), {}};
    }
    if (s.size() == 5 && (s[4] == "result.glb" || s[4] == "result.drc")) {
      require_method(req, {http::verb::get});
      return {job_result(app, req, t, id, s[4] == "result.glb"), {}};
    }
    if (s.size() == 5 && s[4] == "trajectories") {
      require_method(req, {http::verb::put});
      return put_trajectories(app, req, id);
    }
    if (s.size() == 5 && s[4] == "stream") {
      require_method(req, {http::verb::get});
      if (!app.jobs.get(id)) not_found("job", id);
      throw Error(ErrorCode::kInvalidArgument, "GET " + t.path + " needs a WebSocket upgrade (Connection: Upgrade, Upgrade: websocket)");
    }
  }
  throw ServiceError(ServiceCode::kNotFound, "no API route " + t.path);
}

/// Wraps deferred work so it never throws.
std::function<HttpResponse()> guarded(std::function<HttpResponse()> work, unsigned version, bool keep_alive) {
  return [work = std::move(work), version, keep_alive]() -> HttpResponse {
    try {
      return work();
    } catch (const Error& e) {
      return error_response(version, keep_alive, e);
    } catch (const ServiceError& e) {
      return error_response(version, keep_alive, e);
    } catch (const std::exception& e) {
      return error_response(version, keep_alive, 500, "internal", std::string("internal error: ") + e.what());
    }
  };
}

}  // namespace

HttpResponse error_response(unsigned version, bool keep_alive, int status, std::string_view code, const std::string& message,
                            json details) {
  HttpResponse res{static_cast<http::status>(status), version};
  res.set(http::field::server, kServerName);
  res.set(http::field::content_type, "application/json");
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(keep_alive);
  if (!details.is_object()) details = json::object();
  res.body() = json{{"error", {{"code", std::string(code)}, {"message", message}, {"details", details}}}}.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  res.prepare_payload();
  return res;
}

HttpResponse error_response(unsigned version, bool keep_alive, const Error& e) {
  int status = http_status_for(e.code());
  const json& d = e.details();
  if (e.code() == ErrorCode::kLimitExceeded && d.is_object() && d.value("limit", "") == "jobs_per_client") status = 429;
  return error_response(version, keep_alive, status, error_code_name(e.code()), e.what(), d);
}

HttpResponse error_response(unsigned version, bool keep_alive, const ServiceError& e) {
  const json& d = e.details();
  auto res = error_response(version, keep_alive, http_status_for(e.code()), service_code_name(e.code()), e.what(), d);
  if (e.code() == ServiceCode::kMethodNotAllowed && d.is_object() && d.contains("allow"))
    res.set(http::field::allow, d["allow"].get<std::string>());
  if (e.code() == ServiceCode::kOverloaded || e.code() == ServiceCode::kUnavailable)
    res.set(http::field::retry_after, std::to_string(d.is_object() ? d.value("retry_after_s", 2) : 2));
  if (e.code() == ServiceCode::kUnauthorized) res.set(http::field::www_authenticate, "Bearer realm=\"polymorphd\"");
  return res;
}

HttpResponse overloaded_response(const HttpRequest& req) {
  return error_response(req.version(), req.keep_alive(),
                        ServiceError(ServiceCode::kOverloaded, "all workers are busy and the queue is full; retry later", {{"retry_after_s", 2}}));
}

Reply handle_request(App& app, const HttpRequest& req, const std::string& client) {
  try {
    Reply r = route(app, req, client);
    if (r.later) r.later = guarded(std::move(r.later), req.version(), req.keep_alive());
    return r;
  } catch (const Error& e) {
    return {error_for(req, e), {}};
  } catch (const ServiceError& e) {
    return {error_for(req, e), {}};
  } catch (const std::exception& e) {
    return {error_response(req.version(), req.keep_alive(), 500, "internal", std::string("internal error: ") + e.what()), {}};
  }
}

HttpResponse resolve(Reply reply) {
  if (reply.now) return std::move(*reply.now);
  return reply.later();
}

std::optional<HttpResponse> check_stream_upgrade(App& app, const HttpRequest& req, std::string& job_id, bool* follow) {
  try {
    Target t = parse_target(req.target());
    const auto& s = t.segs;
    if (!(s.size() == 5 && s[0] == "api" && s[1] == "v1" && s[2] == "jobs" && s[4] == "stream"))
      throw ServiceError(ServiceCode::kNotFound, "no WebSocket route " + t.path + " (streams are at /api/v1/jobs/{id}/stream)");
    check_token(app, req, t);
    if (!is_id(s[3]) || !app.jobs.get(s[3])) not_found("job", s[3]);
    bool keep = false;
    if (auto q = t.query.find("follow"); q != t.query.end()) {
      if (q->second == "true" || q->second == "1") keep = true;
      else if (q->second != "false" && q->second != "0")
        throw Error(ErrorCode::kInvalidArgument, "query parameter 'follow' must be true, false, 1 or 0 (got '" + q->second.substr(0, 40) + "')",
                    {{"field", "follow"}});
    }
    job_id = s[3];
    if (follow) *follow = keep;
    return std::nullopt;
  } catch (const Error& e) {
    return error_for(req, e);
  } catch (const ServiceError& e) {
    return error_for(req, e);
  } catch (const std::exception& e) {
    return error_response(req.version(), false, 500, "internal", std::string("internal error: ") + e.what());
  }
}

}  // namespace polymorph::server
