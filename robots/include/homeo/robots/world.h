#pragma once
// World interface: a robot and its environment, advanced one control period at a time.
// Worlds never include learners; they see motor vectors in and sensor vectors out.

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

namespace homeo::robots {

/// Simulated seconds per control step for every world (100 Hz control).
inline constexpr double kControlPeriod = 0.01;

/// A block of the world's own recorded state: one trajectory dataset with these columns.
struct StateGroup {
  std::string dataset;               ///< e.g. "world/theta" or "pose"
  std::vector<std::string> columns;  ///< column names ("theta"; "x", "y", "z", "qw", ...)
  std::string unit;
};

/// Why a world stopped being physically valid (NaN state, exploding body, ODE error).
struct WorldFault {
  std::string reason;
};

/// Base class of every world. One object per trial; not shared between threads.
class World {
 public:
  virtual ~World() = default;
  /// Number of sensors n.
  virtual int SensorCount() const = 0;
  /// Number of motors m.
  virtual int MotorCount() const = 0;
  /// Writes the current sensor values x_t (size n). May draw sensor noise from the trial's Rng.
  virtual void Sense(Eigen::VectorXd& x) = 0;
  /// Applies motor commands y_t (size m, each in [-1, 1]) and advances one control period.
  virtual void Act(const Eigen::VectorXd& y) = 0;
  /// Names of the sensor and motor channels (HDF5 "columns" attributes).
  virtual std::vector<std::string> SensorNames() const;
  virtual std::vector<std::string> MotorNames() const;
  /// Layout of the world's own recorded state (pendulum θ and ω; a body's pose, ...).
  virtual std::vector<StateGroup> StateGroups() const = 0;
  /// Writes the world's own state: the columns of every group, in order.
  virtual void State(Eigen::VectorXd& s) const = 0;
  /// A fault if the world left its valid physical range; nullopt while all is well.
  virtual std::optional<WorldFault> Check() const = 0;
  /// Why the trial ends here as a result, not a failure (e.g. "upside down": thesis Ch. 4 stops
  /// a rover trial whose body turned over); nullopt while it goes on. Checked after Check().
  virtual std::optional<std::string> Ended() const { return std::nullopt; }
};

inline std::vector<std::string> World::SensorNames() const {
  std::vector<std::string> v;
  for (int i = 0; i < SensorCount(); ++i) v.push_back("x" + std::to_string(i));
  return v;
}

inline std::vector<std::string> World::MotorNames() const {
  std::vector<std::string> v;
  for (int i = 0; i < MotorCount(); ++i) v.push_back("y" + std::to_string(i));
  return v;
}

}  // namespace homeo::robots
