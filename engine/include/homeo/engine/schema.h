#pragma once
// Field definitions of every spec section, collected from the parameter structs' visitors so
// that the parser, the defaults, the binding into structs and docs/spec.md share one source.

#include <string>
#include <vector>

#include "homeo/engine/spec.h"
#include "homeo/learners/curiosity.h"
#include "homeo/learners/homeokinetic.h"
#include "homeo/learners/model.h"
#include "homeo/learners/noise.h"
#include "homeo/robots/hexapod.h"
#include "homeo/robots/pendulum.h"
#include "homeo/robots/rover.h"
#include "homeo/robots/sphere.h"
#include "homeo/robots/toy1d.h"

namespace homeo::engine {

enum class FieldType { kBool, kInt, kReal, kString, kChoice };

/// One spec key.
struct FieldDef {
  std::string path;         ///< full path, e.g. "robot.alpha"
  FieldType type;
  Value default_value;
  double min = 0, max = 0;  ///< inclusive range for int/real
  bool has_range = false;
  std::vector<std::string> choices;  ///< for kChoice
  std::string kind;         ///< the section kind it belongs to ("" = every kind)
  std::string unit;
  std::string doc;
};

/// A section with a `kind` (robot, controller, model).
struct SectionDef {
  std::string name;                        ///< "robot"
  std::vector<std::string> kinds;          ///< allowed values of <name>.kind
  std::string default_kind;
  std::vector<FieldDef> fields;            ///< fields of every kind (FieldDef::kind tells which)
  std::string doc;
  /// When set, the section exists only if that earlier section's kind is one of active_kinds
  /// (the model only for controllers that have one); otherwise none of its keys may be given.
  std::string active_section;
  std::vector<std::string> active_kinds;
};

/// The whole schema: the [study] fields and the kinded sections.
struct Schema {
  std::vector<FieldDef> study;
  std::vector<SectionDef> sections;
  const SectionDef* Section(const std::string& name) const;
  /// Field of section `s` applicable to kind `kind`, or nullptr.
  const FieldDef* Field(const std::string& path, const std::string& kind) const;
};

/// The schema (built once).
const Schema& GetSchema();

/// Markdown reference of every key (docs/spec.md is this text).
std::string SpecReferenceMarkdown();

/// Builds the learner / world parameter structs from a resolved parameter set.
learners::HomeokineticParams BindHomeokinetic(const ParamSet& p, int n, int m);
robots::Toy1dParams BindToy1d(const ParamSet& p);
robots::PendulumParams BindPendulum(const ParamSet& p);
robots::RoverParams BindRover(const ParamSet& p);
learners::RlsModelParams BindRls(const ParamSet& p);
learners::LwrModelParams BindLwr(const ParamSet& p);
learners::EsnModelParams BindEsn(const ParamSet& p);
learners::RtrlModelParams BindRtrl(const ParamSet& p);
learners::ColouredNoiseParams BindNoise(const ParamSet& p, int n, int m);
learners::CuriosityParams BindCuriosity(const ParamSet& p, int n, int m);
robots::HexapodParams BindHexapod(const ParamSet& p);
robots::SphereParams BindSphere(const ParamSet& p);

}  // namespace homeo::engine
