#pragma once
// Agents of learning runs (docs/rl.md "Tasks and episodes"): controllers that learn from a
// reward over many episodes. The engine's task runner calls them once per RL step; they keep
// what they learned from one episode to the next.

#include <Eigen/Dense>
#include <vector>

#include "homeo/learners/controller.h"
#include "homeo/learners/state.h"

namespace homeo::learners {

class EpisodicAgent {
 public:
  virtual ~EpisodicAgent() = default;

  /// A new episode starts (traces, noise and the TD pairing reset; weights kept).
  virtual void BeginEpisode() = 0;

  /// One RL step: the robot's sensors x (size n, for agents with a sensorimotor part), the task's
  /// state s and the reward r of arriving there; writes the motor commands y (size m, in [−1, 1]).
  virtual void Step(const Eigen::VectorXd& x, const Eigen::VectorXd& s, double r, Eigen::VectorXd& y) = 0;

  /// The episode ends in state s with reward r: the last update, no action.
  virtual void EndEpisode(const Eigen::VectorXd& s, double r) = 0;

  /// The learned value V(s) and the policy's mean command (before exploration) at s, for the
  /// value and policy maps of the report.
  virtual double Value(const Eigen::VectorXd& s) const = 0;
  virtual void Policy(const Eigen::VectorXd& s, Eigen::VectorXd& y) const = 0;

  /// V of the last step, its TD error and the exploration scale, recorded with each row.
  virtual double LastValue() const = 0;
  virtual double LastTdError() const = 0;
  virtual double LastSigma() const = 0;

  /// Parameter matrices to snapshot (critic and actor weights), pointers stay valid.
  virtual std::vector<NamedMatrix> Parameters() const = 0;

  /// False once any weight or trace is NaN/Inf.
  virtual bool Finite() const = 0;

  /// Saves or loads (a.loading()) the agent's whole mutable state, for a checkpoint at an episode
  /// boundary (after EndEpisode, before the next BeginEpisode): loaded into a freshly built agent of
  /// the same configuration, the run continues bit-identically. This includes the state of the
  /// generator the agent draws from while it runs (the learner stream it was given, which the caller
  /// owns); generators used only at construction are not visited, but what was drawn from them is.
  /// Pointers from Parameters() stay valid. Throws std::runtime_error for a blob of another layout
  /// or shape (homeo/learners/state.h).
  virtual void VisitState(StateArchive& a) = 0;
};

}  // namespace homeo::learners
