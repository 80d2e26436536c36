#pragma once
// Reward-weighted correlation learning of a sensor-to-motor (gait / CPG) matrix (thesis Sec 5.4,
// eqs 5.19–5.21), docs/gait-matrix.md: sliding-average correlations between the sensors x and
// the motor commands y, the same correlation weighted by the rectified reward r⁺ = max(r, 0),
// the slow average of the reward-weighted matrix that drives the robot, the gain that lets an
// averaged (and therefore shrunken) matrix sustain a closed-loop cycle y = clip(g·W·x, −1, 1),
// and the designed tripod matrix for the hexapod the learned matrices are compared with.
//
// Index convention throughout (a correction of eqs 5.19/5.20, whose i runs over sensors and j
// over motors): W is m × n, W_ij relates motor i (row) to sensor j (column), so that y = W x.
// Transposing a rotation block reverses the leg cycle, and with it the walking direction.

#include <Eigen/Dense>
#include <array>
#include <numbers>

#include "homeo/learners/state.h"

namespace homeo::learners {

/// Which reading of thesis eq 5.20 RewardWeighted computes.
enum class RewardWeighting {
  /// Eq 5.20 as printed: ⟨r⁺ x̃ ỹ⟩ / (sqrt(⟨r̃⁺²⟩·⟨x̃²⟩·⟨ỹ²⟩) + ε), and exactly 0 everywhere while
  /// ⟨r̃⁺²⟩ < ε (as printed it is 0/0 whenever r⁺ is constant, e.g. before the first positive
  /// reward). Not a correlation coefficient: it is not bounded by 1.
  kAsPrinted,
  /// The correlation under reward-weighted time: ⟨r⁺ x̃ ỹ⟩ / (⟨r⁺⟩·sqrt(⟨x̃²⟩⟨ỹ²⟩)); exactly 0
  /// everywhere while ⟨r⁺⟩ < ε, and 0 in an entry whose sqrt(⟨x̃²⟩⟨ỹ²⟩) < ε.
  kRewardWeightedCorr,
};

/// Sliding-average correlations between n sensors x and m motor commands y (thesis eqs 5.19 and
/// 5.20, with the corrections of docs/gait-matrix.md).
///
/// Every ⟨·⟩ is an exponential average over control steps with time constant τ_W, α = 1/τ_W:
///   ⟨z⟩_t = (1 − α)·⟨z⟩_{t−1} + α·z_t,   every average starting at ⟨z⟩_0 = 0.
/// One Update(x_t, y_t, r_t), in this order:
///   r⁺ = max(r_t, 0)
///   ⟨x⟩, ⟨y⟩, ⟨r⁺⟩ ← their averages including x_t, y_t, r⁺      (the causal inner means)
///   x̃ = x_t − ⟨x⟩,  ỹ = y_t − ⟨y⟩,  r̃⁺ = r⁺ − ⟨r⁺⟩               (centred on the updated means)
///   ⟨x̃_j²⟩, ⟨ỹ_i²⟩, ⟨r̃⁺²⟩, C_ij = ⟨ỹ_i x̃_j⟩, R_ij = ⟨r⁺ ỹ_i x̃_j⟩ ← their averages
/// The reward factor r⁺ in R is not centred (as printed). The reads, with ε = 1e−12:
///   Correlation()  (eq 5.19)  W_ij = C_ij / sqrt(⟨ỹ_i²⟩⟨x̃_j²⟩),  0 where that root is < ε
///   RewardWeighted(kAsPrinted)            (eq 5.20)  see RewardWeighting::kAsPrinted
///   RewardWeighted(kRewardWeightedCorr)              see RewardWeighting::kRewardWeightedCorr
/// Update is allocation-free; the reads that take an output matrix are allocation-free once it
/// has the size m × n. The reward is used as given (the thesis bounds it to [−1, 1]).
/// Throws std::invalid_argument unless sensors ≥ 1, motors ≥ 1 and τ_W ≥ 1 (finite).
class CorrelationEstimator {
 public:
  static constexpr double kEpsilon = 1e-12;

  CorrelationEstimator(int sensors, int motors, double tau_w = 500.0);

  /// One control step: the sensors x (size n), the command y (size m) computed from them and
  /// the reward r. Wrong sizes: std::invalid_argument.
  void Update(const Eigen::VectorXd& x, const Eigen::VectorXd& y, double r);
  /// Back to the state after construction (every average 0, no steps).
  void Reset();

  /// Eq 5.19, m × n (rows motors, columns sensors).
  Eigen::MatrixXd Correlation() const;
  void Correlation(Eigen::MatrixXd& w) const;
  /// Eq 5.20 in the reading `mode`, m × n.
  Eigen::MatrixXd RewardWeighted(RewardWeighting mode) const;
  void RewardWeighted(RewardWeighting mode, Eigen::MatrixXd& w) const;

  int Sensors() const { return static_cast<int>(mean_x_.size()); }
  int Motors() const { return static_cast<int>(mean_y_.size()); }
  double TauW() const { return tau_w_; }
  long Steps() const { return steps_; }
  const Eigen::VectorXd& MeanX() const { return mean_x_; }           ///< ⟨x⟩
  const Eigen::VectorXd& MeanY() const { return mean_y_; }           ///< ⟨y⟩
  const Eigen::VectorXd& VarX() const { return var_x_; }             ///< ⟨x̃²⟩
  const Eigen::VectorXd& VarY() const { return var_y_; }             ///< ⟨ỹ²⟩
  double MeanRewardPlus() const { return mean_r_; }                  ///< ⟨r⁺⟩
  double VarRewardPlus() const { return var_r_; }                    ///< ⟨r̃⁺²⟩
  const Eigen::MatrixXd& Covariance() const { return cov_; }         ///< C = ⟨ỹ x̃ᵀ⟩, m × n
  const Eigen::MatrixXd& RewardCovariance() const { return rcov_; }  ///< R = ⟨r⁺ ỹ x̃ᵀ⟩, m × n
  /// Saves or loads the averages and the step count (τ_W is configuration), homeo/learners/state.h.
  void VisitState(StateArchive& a);

 private:
  double tau_w_, alpha_;
  long steps_ = 0;
  Eigen::VectorXd mean_x_, mean_y_, var_x_, var_y_;
  Eigen::VectorXd xt_, yt_;  // x̃, ỹ of the last Update (scratch)
  double mean_r_ = 0, var_r_ = 0;
  Eigen::MatrixXd cov_, rcov_;
};

/// Thesis eq 5.21: the control matrix as a slow average of the reward-weighted one,
///   W̄(t+1) = ε_W·W^{r+}(t) + (1 − ε_W)·W̄(t),   0 < ε_W ≤ 1,
/// starting at W̄(0) = 0 (or at a given matrix). Update is allocation-free. Throws
/// std::invalid_argument unless 0 < ε_W ≤ 1, the shape is at least 1 × 1 and, in Update, the
/// matrix has W̄'s shape.
class MatrixAverage {
 public:
  MatrixAverage(int rows, int cols, double eps_w = 0.01);
  explicit MatrixAverage(Eigen::MatrixXd initial, double eps_w = 0.01);

  void Update(const Eigen::MatrixXd& w_reward);
  const Eigen::MatrixXd& Value() const { return w_; }  ///< W̄
  double EpsW() const { return eps_w_; }
  /// Saves or loads W̄ in place (ε_W is configuration), homeo/learners/state.h.
  void VisitState(StateArchive& a);

 private:
  double eps_w_;
  Eigen::MatrixXd w_;
};

/// The closed-loop gain g ≥ 0 with spectral radius(g·W) = rho_target: g = rho_target / ρ(W),
/// ρ(W) = max_k |λ_k(W)| (SpectralRadius of homeo/learners/model.h, Eigen's EigenSolver).
/// Returns 0 when ρ(W) ≤ 1e−12·‖W‖_F (this includes W = 0), i.e. when W has no growing mode to
/// scale. A nilpotent W can have a computed ρ of order sqrt(machine ε)·‖W‖ and then gets a large
/// gain. Throws std::invalid_argument for a non-square, empty or non-finite W, or unless
/// rho_target > 0 (finite).
double ClosedLoopGain(const Eigen::MatrixXd& w, double rho_target = 1.05);

/// The closed-loop controller y = clip(g·W·x, −1, 1), elementwise; y is resized to W's rows if
/// needed, allocation-free otherwise. Throws std::invalid_argument unless x has W's columns.
void ClosedLoop(const Eigen::MatrixXd& w, double g, const Eigen::VectorXd& x, Eigen::VectorXd& y);

/// The hexapod's legs in its sensor/motor order (robots/src/hexapod.cc, docs/robots.md).
enum HexapodLeg { kFrontLeft, kFrontRight, kMiddleLeft, kMiddleRight, kRearLeft, kRearRight };
inline constexpr int kHexapodLegs = 6;
/// Sensor and motor index of leg l's hip axes: 2l up/down (+ lifts the leg), 2l+1 front/back
/// (+ moves the foot forward); the same for sensors and motors, on both sides.
constexpr int UpDownIndex(int leg) { return 2 * leg; }
constexpr int FrontBackIndex(int leg) { return 2 * leg + 1; }
/// Tripod signs s_l: tripod A = {FL, MR, RL} has +1, tripod B = {FR, ML, RR} −1.
inline constexpr std::array<double, kHexapodLegs> kTripodSigns = {+1, -1, -1, +1, +1, -1};

/// The designed tripod CPG matrix (thesis Fig 5.3a; the thesis does not print its entries, this
/// is homeo's construction of it), 12 × 12:
///   W_D = (1/6)·(s sᵀ) ⊗ Q,   Q = [[a, −b], [b, a]],  a = ρ cos φ,  b = ρ sin φ,
/// i.e. the 2 × 2 block of motor leg l and sensor leg l' (rows 2l, 2l+1; columns 2l', 2l'+1) is
/// s_l s_l' Q / 6, with Q acting on (up/down, front/back). For a tripod pattern x = s ⊗ z,
/// W_D x = s ⊗ Qz: every leg shares one phase (tripod B in anti-phase), the phase advances by φ
/// per application and the amplitude grows by ρ; each foot goes up → forward → down → backward,
/// so stance pushes backward and the robot walks forward. W_D maps every pattern orthogonal to
/// the tripod patterns to 0: its eigenvalues are ρe^{±iφ} and ten zeros. Throws
/// std::invalid_argument unless ρ is finite and > 0 and φ is finite.
Eigen::MatrixXd DesignedTripodMatrix(double rho = 1.05, double phi = 2 * std::numbers::pi / 50);

}  // namespace homeo::learners
