#pragma once
// A JSON Schema (2020-12) validator for the subset of keywords proto/schemas uses. Keywords it
// does not know make validation fail loudly, so nothing in a schema goes unchecked.

#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace polymorph::test {

class SchemaSet {
 public:
  explicit SchemaSet(std::string dir) : dir_(std::move(dir)) {}

  /// Errors of `value` against schema file `name` (e.g. "job.schema.json"); empty = valid.
  std::vector<std::string> validate(const nlohmann::json& value, const std::string& name) {
    std::vector<std::string> errors;
    check(value, doc(name), name, "$", errors);
    return errors;
  }

  const nlohmann::json& doc(const std::string& name) {
    auto it = docs_.find(name);
    if (it != docs_.end()) return it->second;
    std::ifstream in(dir_ + "/" + name);
    if (!in) throw std::runtime_error("schema file " + dir_ + "/" + name + " not found");
    std::stringstream ss;
    ss << in.rdbuf();
    return docs_[name] = nlohmann::json::parse(ss.str());
  }

 private:
  const nlohmann::json& resolve(const std::string& ref, const std::string& cur_doc, std::string& out_doc) {
    auto hash = ref.find('#');
    std::string file = ref.substr(0, hash);
    out_doc = file.empty() ? cur_doc : file;
    const nlohmann::json& d = doc(out_doc);
    if (hash == std::string::npos || hash + 1 == ref.size()) return d;
    return d.at(nlohmann::json::json_pointer(ref.substr(hash + 1)));
  }

  static bool is_type(const nlohmann::json& v, const std::string& t) {
    if (t == "null") return v.is_null();
    if (t == "boolean") return v.is_boolean();
    if (t == "object") return v.is_object();
    if (t == "array") return v.is_array();
    if (t == "string") return v.is_string();
    if (t == "number") return v.is_number();
    if (t == "integer")
      return v.is_number_integer() || (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>());
    throw std::runtime_error("unknown schema type " + t);
  }

  void check(const nlohmann::json& v, const nlohmann::json& s, const std::string& d, const std::string& at,
             std::vector<std::string>& errors) {
    if (s.is_boolean()) {
      if (!s.get<bool>()) errors.push_back(at + ": not allowed");
      return;
    }
    auto fail = [&](const std::string& msg) { errors.push_back(at + ": " + msg); };
    for (auto it = s.begin(); it != s.end(); ++it) {
      const std::string& k = it.key();
      const nlohmann::json& x = it.value();
      if (k == "$schema" || k == "$id" || k == "$comment" || k == "title" || k == "description" || k == "default" ||
          k == "examples" || k == "format" || k == "deprecated" || k == "readOnly" || k == "writeOnly" ||
          k == "contentMediaType" || k == "contentEncoding" || k == "$defs" || k == "definitions") {
        continue;
      } else if (k == "$ref") {
        std::string nd;
        const nlohmann::json& target = resolve(x.get<std::string>(), d, nd);
        check(v, target, nd, at, errors);
      } else if (k == "type") {
        bool ok = false;
        if (x.is_string()) ok = is_type(v, x.get<std::string>());
        else
          for (const auto& t : x) ok = ok || is_type(v, t.get<std::string>());
        if (!ok) fail("expected type " + x.dump() + ", got " + v.dump().substr(0, 80));
      } else if (k == "enum") {
        bool ok = false;
        for (const auto& e : x) ok = ok || e == v;
        if (!ok) fail("value " + v.dump() + " not in " + x.dump());
      } else if (k == "const") {
        if (v != x) fail("expected " + x.dump() + ", got " + v.dump());
      } else if (k == "properties") {
        if (v.is_object())
          for (auto p = x.begin(); p != x.end(); ++p)
            if (v.contains(p.key())) check(v[p.key()], p.value(), d, at + "." + p.key(), errors);
      } else if (k == "patternProperties") {
        if (v.is_object())
          for (auto p = x.begin(); p != x.end(); ++p)
            for (auto f = v.begin(); f != v.end(); ++f)
              if (std::regex_search(f.key(), std::regex(p.key()))) check(f.value(), p.value(), d, at + "." + f.key(), errors);
      } else if (k == "additionalProperties") {
        if (!v.is_object()) continue;
        for (auto f = v.begin(); f != v.end(); ++f) {
          bool known = s.contains("properties") && s["properties"].contains(f.key());
          if (s.contains("patternProperties"))
            for (auto p = s["patternProperties"].begin(); p != s["patternProperties"].end(); ++p)
              known = known || std::regex_search(f.key(), std::regex(p.key()));
          if (!known) check(f.value(), x, d, at + "." + f.key(), errors);
        }
      } else if (k == "propertyNames") {
        if (v.is_object())
          for (auto f = v.begin(); f != v.end(); ++f) check(nlohmann::json(f.key()), x, d, at + "." + f.key() + "(name)", errors);
      } else if (k == "required") {
        if (v.is_object())
          for (const auto& r : x)
            if (!v.contains(r.get<std::string>())) fail("missing required property '" + r.get<std::string>() + "'");
      } else if (k == "minProperties") {
        if (v.is_object() && v.size() < x.get<size_t>()) fail("fewer than " + x.dump() + " properties");
      } else if (k == "maxProperties") {
        if (v.is_object() && v.size() > x.get<size_t>()) fail("more than " + x.dump() + " properties");
      } else if (k == "items") {
        if (!v.is_array()) continue;
        size_t start = s.contains("prefixItems") ? s["prefixItems"].size() : 0;
        for (size_t i = start; i < v.size(); ++i) check(v[i], x, d, at + "[" + std::to_string(i) + "]", errors);
      } else if (k == "prefixItems") {
        if (v.is_array())
          for (size_t i = 0; i < x.size() && i < v.size(); ++i) check(v[i], x[i], d, at + "[" + std::to_string(i) + "]", errors);
      } else if (k == "minItems") {
        if (v.is_array() && v.size() < x.get<size_t>()) fail("fewer than " + x.dump() + " items");
      } else if (k == "maxItems") {
        if (v.is_array() && v.size() > x.get<size_t>()) fail("more than " + x.dump() + " items");
      } else if (k == "uniqueItems") {
        if (v.is_array() && x.get<bool>())
          for (size_t i = 0; i < v.size(); ++i)
            for (size_t j = i + 1; j < v.size(); ++j)
              if (v[i] == v[j]) fail("items " + std::to_string(i) + " and " + std::to_string(j) + " are equal");
      } else if (k == "minimum") {
        if (v.is_number() && v.get<double>() < x.get<double>()) fail(v.dump() + " < minimum " + x.dump());
      } else if (k == "maximum") {
        if (v.is_number() && v.get<double>() > x.get<double>()) fail(v.dump() + " > maximum " + x.dump());
      } else if (k == "exclusiveMinimum") {
        if (v.is_number() && v.get<double>() <= x.get<double>()) fail(v.dump() + " <= exclusiveMinimum " + x.dump());
      } else if (k == "exclusiveMaximum") {
        if (v.is_number() && v.get<double>() >= x.get<double>()) fail(v.dump() + " >= exclusiveMaximum " + x.dump());
      } else if (k == "minLength") {
        if (v.is_string() && v.get<std::string>().size() < x.get<size_t>()) fail("string shorter than " + x.dump());
      } else if (k == "maxLength") {
        if (v.is_string() && v.get<std::string>().size() > x.get<size_t>()) fail("string longer than " + x.dump());
      } else if (k == "pattern") {
        if (v.is_string() && !std::regex_search(v.get<std::string>(), std::regex(x.get<std::string>())))
          fail("'" + v.get<std::string>() + "' does not match " + x.get<std::string>());
      } else if (k == "allOf") {
        for (const auto& sub : x) check(v, sub, d, at, errors);
      } else if (k == "anyOf" || k == "oneOf") {
        int matches = 0;
        std::vector<std::string> why;
        for (const auto& sub : x) {
          std::vector<std::string> e;
          check(v, sub, d, at, e);
          if (e.empty()) ++matches;
          else why.push_back(e.front());
        }
        if (matches == 0) fail(k + ": no alternative matches (" + (why.empty() ? "" : why.front()) + ")");
        if (k == "oneOf" && matches > 1) fail("oneOf: " + std::to_string(matches) + " alternatives match");
      } else if (k == "not") {
        std::vector<std::string> e;
        check(v, x, d, at, e);
        if (e.empty()) fail("matches a 'not' schema");
      } else if (k == "if" || k == "then" || k == "else") {
        if (k != "if") continue;
        std::vector<std::string> e;
        check(v, x, d, at, e);
        if (e.empty() && s.contains("then")) check(v, s["then"], d, at, errors);
        if (!e.empty() && s.contains("else")) check(v, s["else"], d, at, errors);
      } else if (k == "dependentRequired") {
        if (v.is_object())
          for (auto p = x.begin(); p != x.end(); ++p)
            if (v.contains(p.key()))
              for (const auto& r : p.value())
                if (!v.contains(r.get<std::string>())) fail("'" + p.key() + "' needs '" + r.get<std::string>() + "'");
      } else {
        throw std::runtime_error("schema keyword '" + k + "' in " + d + " is not supported by the test validator");
      }
    }
  }

  std::string dir_;
  std::map<std::string, nlohmann::json> docs_;
};

}  // namespace polymorph::test
