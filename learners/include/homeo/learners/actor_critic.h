#pragma once
// Doya's continuous-time actor-critic (Doya 2000; thesis Sec 5.2, eqs 5.4–5.14, 5.22–5.24),
// docs/rl.md: a normalised Gaussian network (NGnet) over the task's state, a TD critic with an
// exponential eligibility trace, and an actor u = s(A(x) + σ(V)·n) with low-pass exploration
// noise n. Everything is Euler-discretised at the RL step Δt; all random numbers come from the
// Rng given to the constructor (the trial's learner stream).

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/state.h"

namespace homeo::learners {

/// One input dimension of an NGnet: `centres` evenly spaced centres over [lo, hi]. A periodic
/// axis (an angle) wraps with period hi − lo: its centres sit at lo + k·(hi − lo)/centres,
/// k = 0 … centres−1, and distances are taken modulo the period; a non-periodic axis has its
/// centres at lo + k·(hi − lo)/(centres − 1), both ends included.
struct NgnetAxis {
  int centres = 15;
  double lo = -1, hi = 1;
  bool periodic = false;
  /// Centre spacing: (hi − lo)/centres periodic, (hi − lo)/(centres − 1) otherwise.
  double Spacing() const;
};

/// Normalised Gaussian network (thesis eqs 4.10–4.12, Doya's appendix): on the grid of the
/// product of its axes, a_k(x) = exp(−Σ_d ((x_d − c_kd)/s_d)²) with s_d = width_factor ·
/// spacing_d, and b_k = a_k / Σ_l a_l (Σ_k b_k = 1 everywhere, also far outside the grid). The
/// Gaussian factorises over the axes, and so does its normalisation: b is the outer product of
/// the per-axis normalised factors, each computed with a max-shift in the exponent, so b stays
/// finite and sums to 1 however far x lies outside the grid. On a periodic axis the distance is
/// the wrapped one; where the next periodic images of a centre are not negligible (few centres or
/// wide bases) they are added, so b is smooth across the seam (with 15 centres and width_factor 1
/// no image reaches 1e−17 of the largest factor). Basis index k: the last axis varies fastest.
/// Activations uses scratch inside the object: one Ngnet must not be evaluated from two threads
/// at once (each ActorCritic holds its own copy). Throws std::invalid_argument for an empty axis list, hi ≤ lo,
/// fewer than 2 centres on a non-periodic axis (1 on a periodic one) or width_factor ≤ 0.
class Ngnet {
 public:
  Ngnet(std::vector<NgnetAxis> axes, double width_factor = 1.0);
  int Size() const { return size_; }  ///< number of bases K
  int Dimensions() const { return static_cast<int>(axes_.size()); }
  /// b(x) into `b` (resized to K if needed); allocation-free once b has size K. x must have
  /// Dimensions() elements (std::invalid_argument otherwise); a periodic coordinate may be any
  /// real (an accumulated angle gives the same b as its wrapped value).
  void Activations(const Eigen::VectorXd& x, Eigen::VectorXd& b) const;
  /// Centre of basis k.
  Eigen::VectorXd Centre(int k) const;
  const std::vector<NgnetAxis>& Axes() const { return axes_; }

  /// A factored network (thesis Sec 5.5.2.2, docs/rl.md "HK-RL on the hexapod"): the bases of
  /// `parts` side by side, part j over its own consecutive dimensions of the state (part 0 over
  /// the first parts[0].Dimensions(), and so on), each normalised on its own, so the
  /// activations sum to the number of parts. Throws std::invalid_argument for no parts or a
  /// factored part.
  static Ngnet Factored(std::vector<Ngnet> parts);
  /// 1 for a plain network, the number of parts of a factored one.
  int Parts() const { return parts_.empty() ? 1 : static_cast<int>(parts_.size()); }
  /// The part basis k belongs to (0 for a plain network).
  int PartOf(int k) const;

 private:
  std::vector<NgnetAxis> axes_;
  double width_factor_;
  int size_;
  std::vector<double> width_;                    // s_d = width_factor · spacing_d
  std::vector<int> images_;                      // periodic axes: images ±1 … ±images_[d] added
  mutable std::vector<Eigen::VectorXd> factor_;  // per-axis factors (scratch)
  // A factored network: its parts, and where each part's dimensions and bases start.
  std::vector<Ngnet> parts_;
  std::vector<int> dim_start_, basis_start_;
  mutable Eigen::VectorXd part_x_, part_b_;  // scratch
};

/// Doya's squashing s(z) = (2/π)·arctan(πz/2) (thesis eq 5.22, "g" there): odd, s'(0) = 1,
/// s(±∞) = ±1.
double Squash(double z);
/// s⁻¹(y) = (2/π)·tan(πy/2) for |y| < 1; ±∞ for y ≥ 1 or y ≤ −1 (the caller clips).
double SquashInverse(double y);

/// Exploration noise (thesis eq 5.23, τ_n ṅ = −n + N(t)).
enum class NoiseMode {
  kWhite,    ///< N continuous white noise of unit intensity: n ← (1 − Δt/τ_n)n + (√Δt/τ_n)ξ
  kPerStep,  ///< N(0,1) drawn afresh each step:           n ← (1 − Δt/τ_n)n + (Δt/τ_n)ξ
  kUnit,     ///< the same filter scaled to stationary sd 1 at every τ_n: n ← (1 − a)n + √(a(2 − a))ξ
};

struct ActorCriticParams {
  double dt = 0.02;           ///< RL step Δt (s)
  double tau = 1.0;           ///< discount time constant τ (s)
  double kappa = 0.1;         ///< critic trace time constant κ (s), Δt ≤ κ ≤ τ; κ = Δt is TD(0)
  double critic_rate = 1.0;   ///< η_V (w += η_V·Δt·δ·e with e ≈ κ·b: docs/rl.md "Critic")
  double actor_rate = 5.0;    ///< η_A
  double sigma0 = 0.5;        ///< σ_0
  double v0 = 0.0, v1 = 1.0;  ///< σ schedule: σ = σ_0·clip((V_1 − V)/(V_1 − V_0), 0, 1)
  double noise_tau = 0.02;    ///< τ_n (s); at τ_n = Δt the per-step noise is a fresh N(0,1) each step
  NoiseMode noise_mode = NoiseMode::kPerStep;  ///< the settled reading (docs/rl.md "The noise's correlation time")
  double init_weights = 0.0;                   ///< critic and actor weights start uniform in ±init_weights (0: zeros)
};

/// The learner of one learning run: it keeps its weights across episodes; BeginEpisode resets
/// only the trace, the noise and the TD pairing.
///
/// One Step at RL step k with state x_k and reward r_k (docs/rl.md "One step"):
///   V_k = V(x_k) = w·b(x_k)
///   if k > 0 in this episode:
///     V_{k−1} = w·b(x_{k−1})  (the previous state under the current weights, i.e. before this
///                              step's update, as in textbook semi-gradient TD(λ))
///     δ_k = r_k + ((1 − Δt/τ)·V_k − V_{k−1})/Δt
///     e ← (1 − Δt/κ)·e + Δt·b(x_{k−1});  w ← w + η_V·Δt·δ_k·e
///     w^A_j ← w^A_j + η_A·Δt·δ_k·n_{j,k−1}·b(x_{k−1})     (the noise and state of step k−1)
///   σ_k = σ_0·clip((V_1 − V_k)/(V_1 − V_0), 0, 1)  (V_k before this step's update)
///   n_k = noise step;  u_k = s(A(x_k) + σ_k·n_k)  (A with this step's updated weights; each
///   |u_j| ≤ 1, the task scales it)
/// Terminal: EndEpisode(x, r) makes the last TD update of the episode (critic and actor, with
/// the noise and basis of the last Step) with V(x) of the final state; it draws no noise and
/// makes no action.
///
/// Random numbers: at construction, if init_weights > 0, the K critic weights and then the
/// actor weights (output by output, K each) are drawn uniform in ±init_weights; with 0 nothing
/// is drawn. Each Step draws one rng.Normal() per output, in output order.
/// Throws std::invalid_argument unless Δt > 0, τ > 0, κ ≥ Δt, τ_n ≥ Δt, V_1 > V_0, the rates,
/// σ_0 and init_weights are ≥ 0 and actions ≥ 1.
class ActorCritic {
 public:
  /// `actions` outputs; the NGnet is shared by the critic and the actor.
  ActorCritic(const ActorCriticParams& p, Ngnet net, int actions, Rng& rng);

  /// Starts an episode: e = 0, n = 0, and the next Step makes no TD update.
  void BeginEpisode();
  /// One RL step: state x (size = the net's dimensions), reward r of arriving in x; writes u
  /// (resized to `actions` if needed).
  void Step(const Eigen::VectorXd& x, double r, Eigen::VectorXd& u);
  /// The episode's last TD update (no action follows). Afterwards LastValue() is V(x) and
  /// LastTdError() this update's δ. The TD pairing ends here: a following Step makes no update
  /// (call BeginEpisode first, which also resets e and n).
  void EndEpisode(const Eigen::VectorXd& x, double r);

  /// Step with an external exploration signal (thesis Sec 5.5, HK-RL): as Step, but n_k := probe
  /// (size `actions`, else std::invalid_argument) instead of the noise step, so u_k =
  /// s(A(x_k) + σ_k·probe_k) and the next update pairs δ_{k+1} with probe_k. Draws no random
  /// number.
  void StepWithProbe(const Eigen::VectorXd& x, double r, const Eigen::VectorXd& probe, Eigen::VectorXd& u);
  /// Supervised step of the actor (thesis Sec 5.3, eqs 5.16–5.18, the pre-training phase): the
  /// critic makes its TD update exactly as in Step (learning the value of whatever behaviour
  /// drives the robot), the actor makes no TD update; then the actor is fitted to `target` at x_k:
  ///   e^A = target − A(x_k);  w^A_jk ← w^A_jk + rate·e^A_j·b_k(x_k).
  /// σ_k is computed as in Step; the exploration noise is held at 0, so the first Step after a
  /// FitStep makes no actor update. Draws no random number.
  void FitStep(const Eigen::VectorXd& x, double r, const Eigen::VectorXd& target, double rate);
  /// b(x_k) of the last Step, StepWithProbe or FitStep (size K).
  const Eigen::VectorXd& LastBasis() const { return b_prev_; }

  /// V(c_k) at every basis centre c_k (size K).
  Eigen::VectorXd CentreValues() const;
  /// The propagation rule of thesis Sec 5.3 (Fig 5.1, docs/rl.md "Pre-training"): for every
  /// visited basis k, the actor's column k is kept where centre_values[k] ≥ threshold and negated
  /// where it is below; unvisited bases keep their weights. Returns how many columns were negated.
  /// Sizes must agree (K = centre_values.size() = visited.size() = actor.cols()), else
  /// std::invalid_argument.
  static int PropagateBySign(const Eigen::VectorXd& centre_values, const std::vector<bool>& visited, double threshold,
                             Eigen::MatrixXd& actor);

  /// V(x). Value and Policy use scratch inside the object (not safe to call from two threads).
  double Value(const Eigen::VectorXd& x) const;
  void Policy(const Eigen::VectorXd& x, Eigen::VectorXd& a) const;  ///< A(x) (before squashing)
  double LastValue() const { return v_; }                           ///< V_k of the last Step
  double LastTdError() const { return delta_; }                     ///< δ_k of the last Step (0 on an episode's first)
  double LastSigma() const { return sigma_; }
  const Eigen::VectorXd& Noise() const { return n_; }          ///< n_k of the last Step
  const Eigen::VectorXd& CriticWeights() const { return w_; }  ///< size K
  const Eigen::MatrixXd& ActorWeights() const { return wa_; }  ///< actions × K
  const Eigen::VectorXd& Trace() const { return e_; }
  const Ngnet& Net() const { return net_; }
  bool Finite() const { return w_.allFinite() && wa_.allFinite() && e_.allFinite(); }

  /// Replaces the weights (sizes K and actions × K, else std::invalid_argument): for tests and
  /// for schemes that set the actor from outside (pre-training, the propagation rule).
  void SetWeights(const Eigen::VectorXd& critic, const Eigen::MatrixXd& actor);

  /// Saves or loads the weights, the trace, the noise, the TD pairing, the last V, δ and σ and the
  /// state of the generator it draws from (the one given to the constructor), homeo/learners/state.h.
  /// The network and the parameters are configuration (the network's buffers are scratch).
  void VisitState(StateArchive& a);

  /// The σ schedule alone (thesis eq 5.24).
  static double Sigma(const ActorCriticParams& p, double v);
  /// The Euler TD error alone: r + ((1 − Δt/τ)·v − v_prev)/Δt (thesis eq 5.9 discretised).
  static double TdError(const ActorCriticParams& p, double r, double v_prev, double v);

 private:
  void Update(double r, bool actor);                           // the TD update; b_ = b(x_k), v_ = V_k are set
  void Begin(const Eigen::VectorXd& x, double r, bool actor);  // b_k, V_k, the update, σ_k
  void Act(Eigen::VectorXd& u);                                // u_k from A(x_k) and n_k; b_k → b_prev_

  ActorCriticParams p_;
  Ngnet net_;
  Rng& rng_;
  Eigen::VectorXd w_, e_, b_, b_prev_, n_;  // n_ is n_{k−1} until this step's noise step
  Eigen::MatrixXd wa_;
  Eigen::MatrixXd mask_;             // a factored network: 1 where actor j meets a basis of part j (else empty)
  std::vector<int> part_;            // a factored network: the part of each basis
  mutable Eigen::VectorXd scratch_;  // b for Value and Policy
  Eigen::VectorXd err_;              // e^A of FitStep (size actions)
  double v_ = 0, delta_ = 0, sigma_ = 0;
  bool has_prev_ = false;
};

}  // namespace homeo::learners
