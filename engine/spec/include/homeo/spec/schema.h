#pragma once
// The spec schema: the [study] fields and the kinded sections robot, controller and model, with
// every kind's fields collected from the table of kinds (homeo/kinds/registry.h), so that the
// parser, the defaults, the typed trial configurations and docs/spec.md share one source.

#include <memory>
#include <string>
#include <vector>

#include "homeo/kinds/fields.h"

namespace homeo::engine {

/// A section with a `kind` (robot, controller, model).
struct SectionDef {
  std::string name;                ///< "robot"
  std::vector<std::string> kinds;  ///< allowed values of <name>.kind
  std::string default_kind;
  std::vector<FieldDef> fields;  ///< fields of every kind (FieldDef::kind tells which)
  std::string doc;
  /// When set, the section exists only if that earlier section's kind is one of active_kinds
  /// (the model only for controllers that have one); otherwise none of its keys may be given.
  std::string active_section;
  std::vector<std::string> active_kinds;
};

/// A key of a [[claim]] table (claims are not parameters, so they are not FieldDefs).
struct ClaimKeyDef {
  std::string key;       ///< "relation"
  std::string type;      ///< "string" or "real"
  std::string required;  ///< "yes", "" or when it is required ("range: min or max")
  std::string doc;
};

/// The relations a claim may state, in the order the reference lists them.
const std::vector<std::string>& ClaimRelations();

/// The whole schema: the [study] fields, the kinded sections and the keys of a claim.
struct Schema {
  std::vector<FieldDef> study;
  std::vector<SectionDef> sections;
  std::vector<ClaimKeyDef> claim;
  std::vector<ClaimKeyDef> table;  ///< the keys of a [[table]]
  const SectionDef* Section(const std::string& name) const;
  /// Field of section `s` applicable to kind `kind`, or nullptr.
  const FieldDef* Field(const std::string& path, const std::string& kind) const;
};

/// The schema of the kinds registered now (built once per registry generation).
std::shared_ptr<const Schema> GetSchema();

/// Markdown reference of every key (docs/spec.md is this text).
std::string SpecReferenceMarkdown();

}  // namespace homeo::engine
