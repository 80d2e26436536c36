#include "homeo/engine/schema.h"

#include <cstdio>
#include <sstream>

namespace homeo::engine {
namespace {

// ---- Field visitors: the single place where spec keys map onto struct members. ----------------

template <class V>
void VisitToy1d(V& v, robots::Toy1dParams& p) {
  v.Real("alpha", p.alpha, -10, 10, "", "hardware constant α of x_{t+1} = α·y_t + ζ_t");
  v.Real("noise", p.noise, 0, 1, "", "amplitude of the uniform noise ζ ∈ (−noise, noise)");
  v.Real("x0", p.x0, -10, 10, "", "initial sensor value x_0");
}

template <class V>
void VisitPendulum(V& v, robots::PendulumParams& p) {
  v.Real("mass", p.mass, 1e-3, 1e3, "kg", "mass m at the end of the arm");
  v.Real("length", p.length, 1e-2, 1e2, "m", "arm length l, pivot to mass");
  v.Real("friction", p.friction, 0, 100, "N·m·s/rad", "viscous pivot friction μ");
  v.Real("gravity", p.gravity, 0, 100, "m/s²", "gravitational acceleration g");
  v.Real("max_torque", p.max_torque, 0, 1e3, "N·m", "motor torque at y = ±1 (torque = max_torque·y)");
  v.Real("theta0", p.theta0, -3.141592653589793, 3.141592653589793, "rad",
         "initial angle θ_0; 0 is upright, ±π hanging");
  v.Real("omega0", p.omega0, -100, 100, "rad/s", "initial angular velocity ω_0");
  v.Real("omega_scale", p.omega_scale, 1e-3, 1e3, "rad/s",
         "sensor x_3 = ω / omega_scale (2: ω on the scale of cos θ, sin θ in the swing-up)");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "",
         "amplitude of uniform noise added to every sensor (0.1 as in LpzRobots; the controller "
         "escapes rest by amplifying it)");
  v.Real("max_speed", p.max_speed, 1, 1e5, "rad/s", "an angular speed above this fails the trial");
  v.Real("coverage_omega", p.coverage_omega, 1e-3, 1e3, "rad/s",
         "metric only: the state_coverage grid (20×20) spans θ ∈ [−π, π], ω ∈ [−coverage_omega, coverage_omega]");
}

template <class V>
void VisitTerrain(V& v, robots::TerrainParams& p) {
  v.Real("terrain.difficulty", p.difficulty, 0, 1, "",
         "terrain difficulty α: bump height = α·bump_height (0: flat; 1: steepest, still traversable)");
  v.Real("terrain.bump_height", p.bump_height, 0, 0.5, "m", "peak height of the bumps at α = 1");
  v.Real("terrain.bump_spacing", p.bump_spacing, 0.5, 20, "m",
         "distance between bump peaks; the flat channels between them run along x and y");
  v.Real("terrain.arena_size", p.arena_size, 4, 400, "m",
         "side of the walled square arena; the coverage grid's cells are twice the robot's diameter "
         "(20×20 by default)");
}

template <class V>
void VisitRover(V& v, robots::RoverParams& p) {
  VisitTerrain(v, p.terrain);
  v.Real("length", p.length, 0.1, 2, "m", "body capsule length (cylinder part), along x");
  v.Real("radius", p.radius, 0.05, 1, "m", "body capsule radius");
  v.Real("body_mass", p.body_mass, 0.1, 100, "kg", "body mass");
  v.Real("wheel_radius", p.wheel_radius, 0.02, 1, "m", "wheel radius");
  v.Real("wheel_mass", p.wheel_mass, 0.01, 20, "kg", "mass of each wheel");
  v.Real("max_wheel_rate", p.max_wheel_rate, 0.1, 100, "rad/s",
         "wheel rate at motor command ±1; sensors are wheel rates / max_wheel_rate");
  v.Real("max_torque", p.max_torque, 0, 100, "N·m", "torque limit of each wheel motor");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
  v.Real("x0", p.x0, -200, 200, "m", "start position x of the body centre");
  v.Real("y0", p.y0, -200, 200, "m", "start position y of the body centre");
  v.Real("yaw0", p.yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: along +x)");
  v.Real("max_speed", p.max_speed, 0.1, 1000, "m/s", "a faster body fails the trial");
}

template <class V>
void VisitSphere(V& v, robots::SphereParams& p) {
  VisitTerrain(v, p.terrain);
  v.Real("diameter", p.diameter, 0.1, 10, "m", "shell diameter");
  v.Real("shell_mass", p.shell_mass, 0.01, 100, "kg", "shell mass");
  v.Real("mass", p.mass, 0.01, 100, "kg", "each of the three internal masses");
  v.Real("travel", p.travel, 0.01, 0.35, "", "slider range ±travel·diameter (hard stops at 1.3× that)");
  v.Real("kp", p.kp, 0, 1e4, "N/m", "servo force = kp·(e + ki·∫e + kd·ė), limited to ±kp N");
  v.Real("ki", p.ki, 0, 1e3, "1/s",
         "servo integral gain, relative to kp (0.005: kp·ki = 0.5 N/(m·s), ROBOTS.md's KI; at 0.5 the "
         "integral cancels the masses' sag and a resting sphere rolls off on its own)");
  v.Real("kd", p.kd, 0, 1e3, "s", "servo derivative gain, relative to kp");
  v.Real("max_slider_speed", p.max_slider_speed, 0.01, 100, "m/s", "servo speed limit");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
  v.Real("max_speed", p.max_speed, 0.1, 1000, "m/s", "a faster shell fails the trial");
}

template <class V>
void VisitHexapod(V& v, robots::HexapodParams& p) {
  VisitTerrain(v, p.terrain);
  v.Real("trunk_length", p.trunk_length, 0.2, 5, "m", "trunk box along the forward axis (also the coverage diameter)");
  v.Real("trunk_width", p.trunk_width, 0.05, 5, "m", "trunk box width");
  v.Real("trunk_height", p.trunk_height, 0.02, 2, "m", "trunk box height");
  v.Real("mass", p.mass, 0.05, 100, "kg", "total mass");
  v.Real("trunk_mass_fraction", p.trunk_mass_fraction, 0.1, 0.95, "",
         "share of the mass in the trunk; each leg gets an equal share of the rest, a tenth of it in the tarsus");
  v.Real("leg_length", p.leg_length, 0.1, 3, "m", "thigh + shin, two capsules of half this length");
  v.Real("leg_radius", p.leg_radius, 0.005, 0.2, "m", "leg capsule radius");
  v.Real("tarsus_length", p.tarsus_length, 0.01, 0.5, "m", "tarsus (foot) capsule length; rubber(20) contact");
  v.Real("servo_power", p.servo_power, 0, 100, "N·m",
         "hip servo power F: torque limit F·tanh(|2·error/range| + servo_damping)");
  v.Real("servo_damping", p.servo_damping, 0, 10, "", "damp term of the servo torque law");
  v.Real("servo_velocity", p.servo_velocity, 0.1, 1000, "rad/s", "servo V: commanded velocity (V/2)·error");
  v.Real("updown_limit", p.updown_limit, 0.05, 1.4, "rad", "hip up/down range ±; sensor = angle / limit");
  v.Real("frontback_limit", p.frontback_limit, 0.05, 1.4, "rad", "hip front/back range ±; sensor = angle / limit");
  v.Real("knee_stiffness", p.knee_stiffness, 0, 50, "N·m/rad", "passive knee spring, held at angle 0");
  v.Real("knee_damping", p.knee_damping, 0, 0.4, "N·m·s/rad", "passive knee damping");
  v.Real("knee_limit", p.knee_limit, 0.05, 2.5, "rad", "knee range ± (hard stops)");
  v.Real("tarsus_stiffness", p.tarsus_stiffness, 0, 5, "N·m/rad", "passive tarsus spring, held at angle 0");
  v.Real("tarsus_damping", p.tarsus_damping, 0, 0.015, "N·m·s/rad",
         "passive tarsus damping (explicit torque: larger values are unstable for the light tarsus)");
  v.Real("tarsus_limit", p.tarsus_limit, 0.05, 2.5, "rad", "tarsus range ± (hard stops)");
  v.Real("gravity", p.gravity, 0, 100, "m/s²", "gravitational acceleration (6 as in the reference simulation, ROBOTS.md)");
  v.Int("substeps", p.substeps, 1, 20, "", "physics steps per 0.01 s control step (2: control every 2nd step)");
  v.Real("sensor_noise", p.sensor_noise, 0, 1, "", "amplitude of uniform noise added to every sensor");
  v.Bool("hang", p.hang, "hold the trunk fixed in the air, feet 0.3 m above the ground (scaffolding, thesis Sec 3.2.5)");
  v.Real("x0", p.x0, -200, 200, "m", "start position x of the trunk centre");
  v.Real("y0", p.y0, -200, 200, "m", "start position y of the trunk centre");
  v.Real("yaw0", p.yaw0, -3.141592653589793, 3.141592653589793, "rad", "start heading (0: forward along +x)");
  v.Real("max_speed", p.max_speed, 0.1, 1000, "m/s", "a faster trunk fails the trial");
}

template <class V>
void VisitHomeokineticController(V& v, learners::HomeokineticParams& p) {
  v.Real("eps_c", p.eps_c, 0, 100, "", "controller learning rate ε_C (0 freezes C and h)");
  v.Bool("learn_bias", p.learn_bias, "learn the controller bias h");
  v.Real("c_init", p.c_init, -10, 10, "", "initial controller matrix C_0 = c_init·I (m×n)");
  v.Real("h_init", p.h_init, -10, 10, "", "initial controller bias h_0 = h_init·1");
  v.Real("pinv_lambda", p.pinv_lambda, 0, 1, "",
         "λ added to L·Lᵀ in the pseudo-inverse L⁺ = Lᵀ(L·Lᵀ + λI)⁻¹");
  v.Real("clip", p.clip_c, 0, 100, "", "each element of ΔC and Δh is clipped to ±clip per step (0: off)");
  v.Bool("log_error", p.log_error, "logarithmic error: scale the controller update by 0.1/(ηᵀη + 0.001)");
}

template <class V>
void VisitLinearModel(V& v, learners::HomeokineticParams& p) {
  v.Real("eps_a", p.eps_a, 0, 100, "", "model learning rate ε_A (0 freezes A, b and S)");
  v.Real("a_init", p.a_init, -10, 10, "", "initial model matrix A_0 = a_init·I (n×m)");
  v.Real("b_init", p.b_init, -10, 10, "", "initial model bias b_0 = b_init·1");
  v.Bool("extended", p.extended, "extended model x̂ = A·y + b + S·x");
  v.Real("s_init", p.s_init, -10, 10, "", "initial S_0 = s_init·I (n×n), extended model only");
  v.Real("clip", p.clip_a, 0, 100, "", "each element of ΔA, Δb, ΔS is clipped to ±clip per step (0: off)");
}

template <class V>
void VisitRlsModel(V& v, learners::RlsModelParams& p) {
  v.Real("forgetting", p.forgetting, 1e-3, 1, "", "RLS forgetting factor λ (1: none; < 1 tracks a changing map)");
  v.Real("delta", p.delta, 1e-9, 1e6, "", "initial inverse correlation P_0 = I/δ");
  v.Real("a_init", p.a_init, -10, 10, "", "initial model matrix A_0 = a_init·I (n×m)");
}

template <class V>
void VisitLwrModel(V& v, learners::LwrModelParams& p) {
  v.Int("window", p.window, 1, 100000, "samples", "ω: the last ω samples are kept and weighted");
  v.Real("sigma", p.sigma, 1e-3, 100, "", "Gaussian kernel width σ in motor space: w = exp(−‖y − y_k‖²/(2σ²))");
  v.Real("ridge", p.ridge, 1e-9, 1e6, "", "ridge λ, towards the prior A = a_init·I, b = 0");
  v.Real("a_init", p.a_init, -10, 10, "", "prior slope (the prediction before any data)");
}

template <class V>
void VisitEsnModel(V& v, learners::EsnModelParams& p) {
  v.Int("units", p.units, 1, 2000, "", "reservoir size p");
  v.Real("connectivity", p.connectivity, 1e-3, 1, "", "fraction of non-zero reservoir weights W^ss");
  v.Real("spectral_radius", p.spectral_radius, 0, 2, "", "W^ss is scaled to this spectral radius (< 1: echo states)");
  v.Real("input_scaling", p.input_scaling, 0, 10, "", "input weights W^xs, W^ys uniform in ±input_scaling");
  v.Real("eps_a", p.eps_a, 0, 100, "", "learning rate of the output weights W^xo, W^yo, W^so and bias b");
  v.Real("a_init", p.a_init, -10, 10, "", "initial W^yo = a_init·I; W^xo, W^so, b start at 0");
  v.Real("clip", p.clip, 0, 100, "", "each element of an output-weight update is clipped to ±clip per step (0: off)");
  v.Bool("rls_readout", p.rls_readout, "learn the output weights by RLS instead of gradient descent (eps_a, clip unused)");
  v.Real("forgetting", p.forgetting, 1e-3, 1, "", "RLS readout: forgetting factor λ");
  v.Real("delta", p.delta, 1e-9, 1e6, "", "RLS readout: P_0 = I/δ");
}

template <class V>
void VisitRtrlModel(V& v, learners::RtrlModelParams& p) {
  v.Int("units", p.units, 1, 200, "", "hidden units q (cost per step grows as q⁴)");
  v.Real("eps_a", p.eps_a, 0, 100, "", "learning rate of every weight (RTRL for the recurrent ones)");
  v.Real("init_scale", p.init_scale, 0, 10, "",
         "initial input weights uniform in ±init_scale, recurrent weights in ±init_scale/√q");
  v.Real("a_init", p.a_init, -10, 10, "", "initial direct motor-to-output weights W^yo = a_init·I");
  v.Real("clip", p.clip, 0, 100, "", "each element of a weight update is clipped to ±clip per step (0: off)");
}

template <class V>
void VisitCuriosityController(V& v, learners::CuriosityParams& p) {
  v.Real("eps_c", p.eps_c, 0, 100, "", "controller learning rate ε_C (ascent on the learning gain)");
  v.Int("theta", p.theta, 1, 100000, "steps", "θ: the learning gain compares ⟨E⟩ now with ⟨E⟩ θ steps ago");
  v.Real("tau", p.tau, 1, 1e6, "steps", "τ: time constant of the sliding average ⟨E⟩ of the prediction error");
  v.Bool("explore", p.explore, "exploratory factor: scale the update by f = 1/(|D| + δ)");
  v.Real("delta", p.delta, 1e-9, 1e3, "", "δ in the exploratory factor");
  v.Real("c_init", p.c_init, -10, 10, "", "initial controller matrix C_0 = c_init·I (m×n)");
  v.Real("h_init", p.h_init, -10, 10, "", "initial controller bias h_0 = h_init·1");
  v.Real("clip", p.clip_c, 0, 100, "", "each element of ΔC and Δh is clipped to ±clip per step (0: off)");
}

template <class V>
void VisitNoiseController(V& v, learners::ColouredNoiseParams& p) {
  v.Real("tau", p.tau, 1, 1e7, "steps",
         "colour τ: every element c of C and h follows c ← (1 − 1/τ)c + n/√τ (1: white noise)");
  v.Real("amplitude", p.amplitude, 0, 100, "", "n uniform in ±amplitude");
}

/// Collects FieldDefs with the struct's default values.
struct Collector {
  std::string prefix, kind;
  std::vector<FieldDef>* out;
  void Real(const char* name, double& ref, double lo, double hi, const char* unit, const char* doc) {
    out->push_back({prefix + name, FieldType::kReal, Value{ref}, lo, hi, true, {}, kind, unit, doc});
  }
  void Int(const char* name, int& ref, double lo, double hi, const char* unit, const char* doc) {
    out->push_back({prefix + name, FieldType::kInt, Value{std::int64_t{ref}}, lo, hi, true, {}, kind,
                    unit, doc});
  }
  void Bool(const char* name, bool& ref, const char* doc) {
    out->push_back({prefix + name, FieldType::kBool, Value{ref}, 0, 0, false, {}, kind, "", doc});
  }
};

/// Writes resolved values into the struct.
struct Binder {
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
};

template <class P, class F>
void Collect(std::vector<FieldDef>& out, const std::string& prefix, const std::string& kind, F visit) {
  P p;
  Collector c{prefix, kind, &out};
  visit(c, p);
}

Schema BuildSchema() {
  Schema s;
  auto study = [&](const char* name, FieldType t, Value def, double lo, double hi, bool range,
                   const char* unit, const char* doc) {
    s.study.push_back({std::string("study.") + name, t, std::move(def), lo, hi, range, {}, "", unit, doc});
  };
  const StudySettings d;
  study("name", FieldType::kString, Value{std::string()}, 0, 0, false, "",
        "study name (required); letters, digits, '_', '-', '.'; the default run directory is runs/<name>");
  study("description", FieldType::kString, Value{std::string()}, 0, 0, false, "", "free text");
  study("seed", FieldType::kInt, Value{d.seed}, 0, 9.2e18, true, "",
        "study seed; each trial's seed derives from (seed, trial key)");
  study("repetitions", FieldType::kInt, Value{d.repetitions}, 1, 100000, true, "",
        "trials per parameter point (repetition index is part of the trial key)");
  study("duration", FieldType::kReal, Value{d.duration}, 0.01, 1e7, true, "s",
        "simulated seconds per trial (one control step = 0.01 s)");
  study("warmup", FieldType::kReal, Value{d.warmup}, 0, 1e7, true, "s",
        "simulated seconds excluded from metrics; must be < duration");
  study("record_every", FieldType::kInt, Value{d.record_every}, 1, 1e9, true, "steps",
        "control steps between recorded trajectory rows");
  study("snapshot_every", FieldType::kInt, Value{d.snapshot_every}, 1, 1e9, true, "steps",
        "control steps between snapshots of the controller and model parameters");

  SectionDef robot{"robot", {"toy1d", "pendulum", "rover", "sphere", "hexapod"}, "toy1d", {}, "the world: robot and environment", "", {}};
  Collect<robots::Toy1dParams>(robot.fields, "robot.", "toy1d",
                               [](auto& v, auto& p) { VisitToy1d(v, p); });
  Collect<robots::PendulumParams>(robot.fields, "robot.", "pendulum",
                                  [](auto& v, auto& p) { VisitPendulum(v, p); });
  Collect<robots::RoverParams>(robot.fields, "robot.", "rover", [](auto& v, auto& p) { VisitRover(v, p); });
  Collect<robots::SphereParams>(robot.fields, "robot.", "sphere", [](auto& v, auto& p) { VisitSphere(v, p); });
  Collect<robots::HexapodParams>(robot.fields, "robot.", "hexapod", [](auto& v, auto& p) { VisitHexapod(v, p); });
  SectionDef controller{"controller", {"homeokinetic", "noise", "curiosity"}, "homeokinetic", {}, "the controller", "", {}};
  Collect<learners::HomeokineticParams>(controller.fields, "controller.", "homeokinetic",
                                        [](auto& v, auto& p) { VisitHomeokineticController(v, p); });
  Collect<learners::ColouredNoiseParams>(controller.fields, "controller.", "noise",
                                         [](auto& v, auto& p) { VisitNoiseController(v, p); });
  Collect<learners::CuriosityParams>(controller.fields, "controller.", "curiosity",
                                     [](auto& v, auto& p) { VisitCuriosityController(v, p); });
  SectionDef model{"model", {"linear", "rls", "lwr", "esn", "rtrl"}, "linear", {},
                   "the controller's internal forward model (controller.kind \"homeokinetic\" and \"curiosity\")",
                   "controller", {"homeokinetic", "curiosity"}};
  Collect<learners::HomeokineticParams>(model.fields, "model.", "linear",
                                        [](auto& v, auto& p) { VisitLinearModel(v, p); });
  Collect<learners::RlsModelParams>(model.fields, "model.", "rls", [](auto& v, auto& p) { VisitRlsModel(v, p); });
  Collect<learners::LwrModelParams>(model.fields, "model.", "lwr", [](auto& v, auto& p) { VisitLwrModel(v, p); });
  Collect<learners::EsnModelParams>(model.fields, "model.", "esn", [](auto& v, auto& p) { VisitEsnModel(v, p); });
  Collect<learners::RtrlModelParams>(model.fields, "model.", "rtrl", [](auto& v, auto& p) { VisitRtrlModel(v, p); });
  s.sections = {std::move(robot), std::move(controller), std::move(model)};
  return s;
}

std::string TypeName(const FieldDef& f) {
  switch (f.type) {
    case FieldType::kBool: return "bool";
    case FieldType::kInt: return "integer";
    case FieldType::kReal: return "real";
    case FieldType::kString: return "string";
    case FieldType::kChoice: return "string";
  }
  return "?";
}

std::string RangeText(const FieldDef& f) {
  if (!f.has_range) return "";
  auto num = [&](double v) {
    if (f.type == FieldType::kInt) return std::to_string(static_cast<long long>(v));
    return ValueText(Value{v});
  };
  return "[" + num(f.min) + ", " + num(f.max) + "]";
}

}  // namespace

const SectionDef* Schema::Section(const std::string& name) const {
  for (const auto& s : sections)
    if (s.name == name) return &s;
  return nullptr;
}

const FieldDef* Schema::Field(const std::string& path, const std::string& kind) const {
  const auto dot = path.find('.');
  const SectionDef* s = Section(path.substr(0, dot));
  if (!s) return nullptr;
  for (const auto& f : s->fields)
    if (f.path == path && (f.kind.empty() || f.kind == kind)) return &f;
  return nullptr;
}

const Schema& GetSchema() {
  static const Schema schema = BuildSchema();
  return schema;
}

std::string SpecReferenceMarkdown() {
  const Schema& s = GetSchema();
  std::ostringstream o;
  o << "# Study spec reference\n\n"
       "<!-- Generated by `homeo spec-doc` from the same field definitions the parser uses;\n"
       "     a test fails when this file and the parser disagree. Do not edit by hand. -->\n\n"
       "A study spec is a TOML file with the sections below. Every key is optional unless marked\n"
       "required; unknown keys are errors. Numbers must be finite; integers are accepted where a\n"
       "real is expected. Parameter paths (`robot.*`, `controller.*`, `model.*`) can be swept\n"
       "(see [Sweeps](#sweeps)); `study.*` cannot.\n\n";
  auto row = [&](const FieldDef& f) {
    o << "| `" << f.path << "` | " << TypeName(f) << " | ";
    const std::string dv = ValueText(f.default_value);
    o << (f.path == "study.name" ? "required" : (dv == "\"\"" ? "" : "`" + dv + "`")) << " | "
      << RangeText(f) << " | " << f.unit << " | " << f.doc << " |\n";
  };
  o << "## [study]\n\n| key | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& f : s.study) row(f);
  for (const auto& sec : s.sections) {
    o << "\n## [" << sec.name << "]\n\n" << sec.doc << ". `" << sec.name << ".kind` is one of ";
    for (std::size_t i = 0; i < sec.kinds.size(); ++i)
      o << (i ? ", " : "") << "`\"" << sec.kinds[i] << "\"`";
    o << " (default `\"" << sec.default_kind << "\"`); each kind has its own keys, and a key of\n"
      << "another kind is an error.\n";
    for (const auto& kind : sec.kinds) {
      o << "\n### " << sec.name << ".kind = \"" << kind << "\"\n\n"
        << "| key | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
      for (const auto& f : sec.fields)
        if (f.kind == kind) row(f);
    }
  }
  o << R"(
## Sweeps

```toml
[sweep.grid]                 # Cartesian product of every list
"controller.eps_c" = [0.01, 0.1]
"model.eps_a"      = [0.01, 0.1]

[sweep.zip]                  # lists of equal length that advance together
"robot.alpha" = [0.5, 1.0]
"robot.noise" = [0.01, 0.02]

[[sweep.variants]]           # sub-sweeps, each with its own fixed values, grid and zip
name = "toy"
set  = { "robot.kind" = "toy1d" }
grid = { "controller.eps_c" = [0.5, 1.0] }
```

| key | type | meaning |
|---|---|---|
| `sweep.grid` | table: path → non-empty list | Cartesian product over the listed values |
| `sweep.zip` | table: path → list, all of one length | the lists advance together |
| `sweep.variants` | array of tables | each variant: `name` (string), `set` (path → value), `grid`, `zip` |

The parameter points are: for each variant in order (or once, with no variants), the fixed
values of the base sections overridden by the variant's `set`, times the product of the
top-level and the variant's `grid` axes (in the order written, the last axis fastest), times
the rows of the `zip` lists. Each point is run `study.repetitions` times. Values in a list must
be distinct. Two points that resolve to the same parameters are run once.

A trial's **key** is a hash of its canonical resolved parameters (every key of its kinds, with
defaults filled in), the `study` settings seed, duration, warmup, record_every and
snapshot_every, its repetition index and the model version; its **seed** derives from the
study seed and the key. Editing a study never changes the numbers of a trial whose key stays.

## [report]

What `homeo report DIR` draws. Without `[[report.plot]]` it draws the defaults: for the
parameters the study sweeps, prediction error, coverage and path length against
`robot.terrain.difficulty` (thesis Figs 4.4-4.6); Pareto fronts of coverage and of path length
against prediction error when learning rates are swept (Figs 4.7-4.8); heatmaps over
`controller.eps_c` × `model.eps_a`, or lines against the one swept (Fig 4.9); coverage against
`controller.tau` for the noise controller (Fig 4.10); x, c and h over time of a toy1d trial
(Fig 3.2); the pendulum's visited (θ, ω) (Fig 3.6); the path of a mobile robot with its visited
coverage cells (Fig 4.3). Curves are split by `robot.kind`, `model.kind` and `controller.kind`
where they vary. Changing `[report]` does not change any trial's key.

```toml
[report]
defaults = true          # also draw the defaults (default: only when no plot is declared)

[[report.plot]]
kind = "pareto"          # line, scatter, pareto, heatmap or path
x = "pred_error"         # parameter path or metric (path plots: a trajectory series or "t")
y = "coverage"
group = ["model.kind"]   # one curve (heatmaps, path plots: one panel) per value
where = "\"robot.terrain.difficulty\" = 0.5"   # SQL condition on the results view
x_sense = "min"          # pareto: directions of the objectives
y_sense = "max"
title = "Fronts at α = 0.5"
```

| key | kinds | meaning |
|---|---|---|
| `kind` | all | `line` (aggregate of y per x value, 95 % CI bars), `scatter` (a point per parameter point, or per trial with `aggregate = "none"`), `pareto` (means per parameter point; the non-dominated ones joined; hypervolume in the legend), `heatmap` (aggregate of `z` per (x, y) cell), `path` (series of one trial's trajectory) |
| `x`, `y` | all | parameter paths or metrics; path plots: trajectory series `"dataset"`, `"dataset[column]"` or `"dataset[row,column]"` for snapshots (e.g. `"pose[0]"`, `"world/theta"`, `"controller/C[0,0]"`), x may be `"t"`, and y a list |
| `z` | heatmap | the metric coloured |
| `group` | all | parameter path or list of them |
| `aggregate` | line, scatter, heatmap | `mean` (default), `median`, `none` (every trial; not for heatmaps) |
| `where` | all | SQL condition on the `results` view (docs/schema.md) |
| `trial` | path | the key of the trial to draw (default: the first done trial of each group) |
| `cells` | path | shade the coverage cells visited after the warm-up (mobile robots) |
| `x_sense`, `y_sense` | pareto | `min` or `max` (default: minimise x, maximise y) |
| `log_x`, `log_y` | all | logarithmic axes |
| `title` | all | the figure's title (text, escaped in HTML) |
)";
  return o.str();
}

learners::HomeokineticParams BindHomeokinetic(const ParamSet& p, int n, int m) {
  learners::HomeokineticParams hp;
  hp.n = n;
  hp.m = m;
  Binder c{"controller.", &p};
  VisitHomeokineticController(c, hp);
  Binder mo{"model.", &p};
  VisitLinearModel(mo, hp);
  return hp;
}

namespace {
/// The struct T with the resolved values of p under `prefix` written in by `visit`.
template <class T, class F>
T BindWith(const ParamSet& p, const char* prefix, F visit, T t = T{}) {
  Binder b{prefix, &p};
  visit(b, t);
  return t;
}
template <class T>
T WithShape(int n, int m) {
  T t;
  t.n = n;
  t.m = m;
  return t;
}
}  // namespace

learners::RlsModelParams BindRls(const ParamSet& p) {
  return BindWith<learners::RlsModelParams>(p, "model.", [](auto& v, auto& t) { VisitRlsModel(v, t); });
}
learners::LwrModelParams BindLwr(const ParamSet& p) {
  return BindWith<learners::LwrModelParams>(p, "model.", [](auto& v, auto& t) { VisitLwrModel(v, t); });
}
learners::EsnModelParams BindEsn(const ParamSet& p) {
  return BindWith<learners::EsnModelParams>(p, "model.", [](auto& v, auto& t) { VisitEsnModel(v, t); });
}
learners::RtrlModelParams BindRtrl(const ParamSet& p) {
  return BindWith<learners::RtrlModelParams>(p, "model.", [](auto& v, auto& t) { VisitRtrlModel(v, t); });
}
learners::CuriosityParams BindCuriosity(const ParamSet& p, int n, int m) {
  return BindWith(p, "controller.", [](auto& v, auto& t) { VisitCuriosityController(v, t); },
                  WithShape<learners::CuriosityParams>(n, m));
}
learners::ColouredNoiseParams BindNoise(const ParamSet& p, int n, int m) {
  return BindWith(p, "controller.", [](auto& v, auto& t) { VisitNoiseController(v, t); },
                  WithShape<learners::ColouredNoiseParams>(n, m));
}
robots::Toy1dParams BindToy1d(const ParamSet& p) {
  return BindWith<robots::Toy1dParams>(p, "robot.", [](auto& v, auto& t) { VisitToy1d(v, t); });
}
robots::RoverParams BindRover(const ParamSet& p) {
  return BindWith<robots::RoverParams>(p, "robot.", [](auto& v, auto& t) { VisitRover(v, t); });
}
robots::SphereParams BindSphere(const ParamSet& p) {
  return BindWith<robots::SphereParams>(p, "robot.", [](auto& v, auto& t) { VisitSphere(v, t); });
}
robots::HexapodParams BindHexapod(const ParamSet& p) {
  return BindWith<robots::HexapodParams>(p, "robot.", [](auto& v, auto& t) { VisitHexapod(v, t); });
}

robots::PendulumParams BindPendulum(const ParamSet& p) {
  robots::PendulumParams pp;
  Binder b{"robot.", &p};
  VisitPendulum(b, pp);
  return pp;
}

}  // namespace homeo::engine
