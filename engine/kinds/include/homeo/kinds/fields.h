#pragma once
// Parameter values and field definitions: the vocabulary shared by the table of kinds, the spec
// parser and the plan. Each parameter struct has one visitor (next to its kind's registration)
// that names its fields with type, range, unit and meaning; the archives below read it to list
// the fields with their defaults (FieldCollector) or to write resolved values in (FieldBinder),
// so a field is described exactly once.

#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace homeo::engine {

/// A parameter value: bool, integer, real or string.
using Value = std::variant<bool, std::int64_t, double, std::string>;

/// A fully resolved parameter set: every applicable field with its value, sorted by path.
using ParamSet = std::map<std::string, Value>;

/// Canonical text of a value (used for keys, JSON and display). Reals: the shortest text that
/// reads back to the same double, plain for magnitudes in [1e-4, 1e15), exponent otherwise.
std::string ValueText(const Value& v);

enum class FieldType { kBool, kInt, kReal, kString, kChoice };

/// One spec key.
struct FieldDef {
  std::string path;  ///< full path, e.g. "robot.alpha"
  FieldType type;
  Value default_value;
  double min = 0, max = 0;  ///< inclusive range for int/real
  bool has_range = false;
  std::vector<std::string> choices;  ///< for kChoice
  std::string kind;                  ///< the section kind it belongs to ("" = every kind)
  std::string unit;
  std::string doc;
  /// Set when the default has changed since trial keys were made (key version 2): the value that
  /// counts as "at the default" for the key, so that a trial keeps its key exactly when its
  /// behaviour is unchanged (docs/storage.md "Trial keys that survive a changed default").
  std::optional<Value> key_default;
  /// The value a trial key compares with: key_default if set, else default_value.
  const Value& KeyDefault() const { return key_default ? *key_default : default_value; }
};

/// Archive that lists a parameter struct's fields with its default values.
struct FieldCollector {
  std::string prefix, kind;
  std::vector<FieldDef>* out;
  void Real(const char* name, double& ref, double lo, double hi, const char* unit, const char* doc) {
    out->push_back({prefix + name, FieldType::kReal, Value{ref}, lo, hi, true, {}, kind, unit, doc, std::nullopt});
  }
  void Int(const char* name, int& ref, double lo, double hi, const char* unit, const char* doc) {
    out->push_back(
        {prefix + name, FieldType::kInt, Value{std::int64_t{ref}}, lo, hi, true, {}, kind, unit, doc, std::nullopt});
  }
  void Bool(const char* name, bool& ref, const char* doc) {
    out->push_back({prefix + name, FieldType::kBool, Value{ref}, 0, 0, false, {}, kind, "", doc, std::nullopt});
  }
  /// A string that must be one of `choices` (the parser rejects any other).
  void Choice(const char* name, std::string& ref, std::initializer_list<const char*> choices, const char* doc) {
    out->push_back({prefix + name,
                    FieldType::kChoice,
                    Value{ref},
                    0,
                    0,
                    false,
                    {choices.begin(), choices.end()},
                    kind,
                    "",
                    doc,
                    std::nullopt});
  }
  /// Field `name` (declared before) had the default `earlier` when trial keys were made: a trial
  /// whose value is `earlier` keeps its key, and one at today's default is keyed by its value.
  void KeyedAt(const char* name, Value earlier) {
    for (auto& f : *out)
      if (f.path == prefix + name) {
        f.key_default = std::move(earlier);
        return;
      }
    throw std::logic_error(std::string("KeyedAt: no field ") + prefix + name + " declared before it");
  }
};

/// Archive that writes the resolved values of a parameter set into a parameter struct (fields
/// absent from the set keep the struct's defaults).
struct FieldBinder {
  std::string prefix;
  const ParamSet* params;
  const Value* Find(const char* name) const {
    auto it = params->find(prefix + name);
    return it == params->end() ? nullptr : &it->second;
  }
  void Real(const char* name, double& ref, double, double, const char*, const char*) {
    if (const Value* v = Find(name)) {
      if (auto d = std::get_if<double>(v)) ref = *d;
      if (auto i = std::get_if<std::int64_t>(v)) ref = static_cast<double>(*i);
    }
  }
  void Int(const char* name, int& ref, double, double, const char*, const char*) {
    if (const Value* v = Find(name))
      if (auto i = std::get_if<std::int64_t>(v)) ref = static_cast<int>(*i);
  }
  void Bool(const char* name, bool& ref, const char*) {
    if (const Value* v = Find(name))
      if (auto b = std::get_if<bool>(v)) ref = *b;
  }
  void Choice(const char* name, std::string& ref, std::initializer_list<const char*>, const char*) {
    if (const Value* v = Find(name))
      if (auto s = std::get_if<std::string>(v)) ref = *s;
  }
  void KeyedAt(const char*, const Value&) {}
};

/// The fields of parameter struct P under `prefix` for section kind `kind`, read from `visit`.
template <class P, class F>
std::vector<FieldDef> CollectFields(const std::string& prefix, const std::string& kind, F visit, P p = P{}) {
  std::vector<FieldDef> out;
  FieldCollector c{prefix, kind, &out};
  visit(c, p);
  return out;
}

/// P with the values of `params` under `prefix` written in by `visit`, starting from `init`.
template <class P, class F>
P BindFields(const ParamSet& params, const std::string& prefix, F visit, P init = P{}) {
  FieldBinder b{prefix, &params};
  visit(b, init);
  return init;
}

}  // namespace homeo::engine
