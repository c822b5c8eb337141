// The distribution-matching toy (algorithm.md §8; the paper's section "Normalizing Flows and SAC"):
// fit a state-free policy — a diagonal Gaussian, optionally followed by radial flows — to a fixed
// Gaussian-mixture target p, tempered to p^{1/alpha}, under reverse KL (the SAC actor objective),
// forward KL, Jensen–Shannon or a linear switch between the KLs.
//
// The policy's sample path and log-density are the training policy's kernels, not a second copy:
//
//   mean, o, eps ──gaussian_forward──► u ──radial_flows_forward──► x,  log q = Σ logp_gauss − logdet
//
// and every gradient goes back through gaussian_backward and radial_flows_backward (float SIMD kernels
// in the fit, their double `_ref` twins in the finite-difference tests). Only the toy's own pieces live
// here: the target's log-density and gradient (the role Q plays in SAC), the f-divergence weights of
// §8.2, the flow inverse (§5.3, needed to evaluate log q at a point that is not a fresh sample), the
// product with the inverse flow Jacobian (for forward KL with target samples) and the quadrature.
//
// Layouts: points and samples are column-major (m, B) like the flow kernels: element (row b, dim d) at
// x[d·B + b]. Policy parameters are one flat block [mean (m) | s (m) | flows N·(m + 2)], where s is
// log sigma (ToyLogStd::Free, §8.3) or the raw head output o of the training policy's tanh-rescaled
// log-std (ToyLogStd::TanhBounded); either way the base runs through gaussian_forward/backward.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rl/rng.h"

namespace hsac::research {

// Flow = the Gaussian followed by ToyConfig::flows (3) radial flows with global parameters
enum class ToyPolicy { Gaussian, Flow };

// rkl, fkl (policy-sample IS), fkl_target (target samples), js (policy-sample IS), switch
enum class ToyObjective { ReverseKl, ForwardKl, ForwardKlTarget, Js, Switch };

// the paper's switch goes from reverse KL at step 0 to forward KL at the last step
enum class ToySwitchOrder { ReverseToForward, ForwardToReverse };

// how the switch estimates its forward-KL part: importance-weighted policy samples or target samples
enum class ToyForwardEstimator { PolicySamples, TargetSamples };

// the base's log-std parameter: Free (§8.3: log sigma itself) or TanhBounded (the policy head's raw
// output o, rho = rmin + (rmax − rmin)(tanh o + 1)/2, as in training)
enum class ToyLogStd { Free, TanhBounded };

// user-facing knobs; defaults are algorithm.md §8.3
struct ToyConfig {
    ToyPolicy policy = ToyPolicy::Gaussian;
    ToyObjective objective = ToyObjective::ReverseKl;
    ToySwitchOrder switch_order = ToySwitchOrder::ReverseToForward;
    ToyForwardEstimator switch_forward = ToyForwardEstimator::TargetSamples;
    int dim = 1;         // 1 or 2
    double alpha = 1.0;  // temperature: the policy fits p^{1/alpha} / Z
    std::uint64_t seed = 0;
    int steps = 10000;
    int batch = 256;        // fresh policy (and target) samples per step
    int flows = 3;          // radial flows of the Flow policy
    float lr = 1e-3f;       // Adam on the base Gaussian
    float flow_lr = 1e-3f;  // Adam on the flows (a separate optimiser)
    float clip = 10.0f;     // global gradient-norm clip over both blocks (≤ 0: off)
    float mu0 = 1.0f;       // initial mean (1-D) or first coordinate of it (2-D; the rest 0)
    float sigma0 = 1.0f;    // initial standard deviation
    ToyLogStd log_std = ToyLogStd::Free;
    float log_std_min = -5.0f, log_std_max = 2.0f;  // TanhBounded: the policy heads' bounds (§7.1)
    float z0_init_sd = 0.1f;                        // flow centres z0 ~ N(0, sd²); x = y = 0 (identity)
    // estimate log Z by self-normalised importance sampling, as RL would have to, instead of using the
    // target's exact normaliser (reverse KL is unaffected)
    bool self_normalize = false;
    float log_ratio_clamp = 30.0f;  // log r is clamped above before exponentiating (§8.2)
};

// "gaussian", "flow", "rkl", "fkl", "fkl_target", "js", "switch"; return false on an unknown name
bool toy_policy_parse(ToyPolicy* out, const std::string& name);
bool toy_objective_parse(ToyObjective* out, const std::string& name);
const char* toy_policy_name(ToyPolicy p);
const char* toy_objective_name(ToyObjective o);

// Validates a config: throws std::invalid_argument naming the bad field.
void toy_config_check(const ToyConfig& cfg);

// The tempered Gaussian mixture p^{1/alpha} / Z with isotropic components. Modes lie on the first
// axis (the §8.3 targets), which makes p^{1/alpha} separable: the first coordinate has a tabulated
// density, the others are N(0, sd²·alpha) exactly.
struct ToyTarget {
    int dim = 1;
    std::vector<double> weights;  // K mixture weights (sum 1)
    std::vector<double> centres;  // K first coordinates, ascending (the other coordinates are 0)
    double sd = 0.5;
    double alpha = 1.0;
    double log_z = 0.0;               // log ∫ p^{1/alpha}
    std::vector<double> log_weights;  // log of weights
    double log_norm_dim = 0.0;        // −log(2π sd²)/2: the Gaussian normaliser per dimension
    // inverse-CDF table of the first coordinate's tempered marginal (used when alpha ≠ 1)
    double table_lo = 0.0, table_step = 0.0;
    std::vector<double> table_cdf;
};

// The §8.3 target: 0.5 N(−2, 0.5²) + 0.5 N(2, 0.5²) in 1-D, the same at (±2, 0) in 2-D, tempered.
ToyTarget toy_target_make(int dim, double alpha);

// Normalised log-density of the tempered target at B points x (m, B): logp (B) is written, and
// dx (m, B), when not null, is written with ∇ₓ log p.
template <class T>
void toy_target_log_density(T* logp, T* dx, const T* x, const ToyTarget& target, int B);

// B exact samples (m, B) of the tempered target (alpha ≠ 1: the first coordinate by the inverse CDF
// of a 1e-3-step table, linear between nodes).
template <class T>
void toy_target_sample(T* x, rl::RngStream& rng, const ToyTarget& target, int B);

// n independent standard normals by Box–Muller (float: float math on 24-bit uniforms, the fit's
// noise; double: double math on 53-bit uniforms)
template <class T>
void toy_normal_fill(T* x, rl::RngStream& rng, std::size_t n);

// Parameter block layout of a policy with N flows in dimension m.
struct ToyLayout {
    int m = 1;
    int N = 0;

    std::size_t base_count() const { return std::size_t(2 * m); }

    std::size_t flow_count() const { return std::size_t(N) * std::size_t(m + 2); }

    std::size_t total() const { return base_count() + flow_count(); }
};

ToyLayout toy_layout(const ToyConfig& cfg);

// The §8.3 initialisation: mean (mu0, 0, …), s such that sigma = sigma0, flows at identity (x = y = 0)
// with centres N(0, z0_init_sd²) drawn from stream 1 of cfg.seed. Writes layout.total() floats.
void toy_params_init(float* params, const ToyConfig& cfg);

// Coefficients of the four loss terms at one step (the objective, and for the switch its schedule).
struct ToyLossWeights {
    double reverse = 0;         // mean over policy samples of −log r
    double forward = 0;         // mean over policy samples of r log r (importance-weighted forward KL)
    double js = 0;              // mean over policy samples of f_JS(r)
    double forward_target = 0;  // −mean over target samples of log q
};

// weights of cfg's objective at step (0-based) of cfg.steps: the switch moves linearly with step/steps
ToyLossWeights toy_loss_weights(const ToyConfig& cfg, int step);

// Scratch for one loss evaluation on B policy samples and B target samples; sized once, reused.
template <class T>
struct ToyWorkspace {
    int m = 1, N = 0, B = 0;
    std::vector<T> mean, o, rho, logp_gauss, zs, logdet, logq, logp, dlogp_target;
    std::vector<T> dx, dlogdet, dlogp_gauss, du, dmean, dout, g, w, du_scratch, dparams_scratch;
    std::vector<T> xt;  // inverse-path states ((N + 1), m, B) of the target samples
    std::vector<T> eps_t;
    T rmin = T(0), rmax = T(0);    // the head kernel's bounds for this parameter block
    double chain[2] = {1.0, 1.0};  // dLoss/ds = chain · dLoss/do per dimension

    ToyWorkspace(const ToyLayout& layout, int batch);
};

// Loss of one step and its gradient. eps (m, B): the policy's standard-normal noise; xt (m, B): target
// samples (only read when w.forward_target ≠ 0; may be null otherwise). The loss is
// w.reverse·mean(−log r) + w.forward·mean(r log r) + w.js·mean(f_JS(r)) − w.forward_target·mean log q(xt)
// with log r = log p(x) − log q(x) at the policy samples x (§8.2; log r clamped above at cfg's clamp).
// grad (layout.total()) += the gradient when not null. T = float runs the SIMD kernels, T = double
// their references. Returns the loss.
template <class T>
double toy_loss_backward(T* grad, ToyWorkspace<T>& ws, const T* params, const T* eps, const T* xt,
                         const ToyTarget& target, const ToyConfig& cfg, const ToyLossWeights& w);

// Policy samples: x (m, B) = the flows applied to mean + sigma·eps; logq (B) written when not null.
// params hold T copies of the layout of cfg (its log-std bounds are used).
template <class T>
void toy_policy_sample(T* x, T* logq, ToyWorkspace<T>& ws, const T* params, const T* eps,
                       const ToyConfig& cfg);

// Policy log-density at B arbitrary points x (m, B) via the flow inverse (§5.3), then the training
// kernels' forward from the recovered base point. logq (B) is written. Returns max |x − f(f⁻¹(x))|.
template <class T>
double toy_policy_log_density(T* logq, ToyWorkspace<T>& ws, const T* params, const T* x,
                              const ToyConfig& cfg);

// The inverse pass of a stack of N flows: zs[N] (m, B) is read and zs[t − 1] = f_t⁻¹(zs[t]) written for
// t = N..1 (zs holds (N + 1)·m·B), in closed form (algorithm.md §5.3).
template <class T>
void toy_flows_inverse(T* zs, const T* params, int N, int B, int m);

// One fit: steps of Adam from toy_params_init. The fit is deterministic for a seed.
struct ToyFit {
    std::vector<float> params;
    double final_loss = 0;   // loss of the last step (its own weights)
    double seconds = 0;      // wall time of the steps
    double cpu_seconds = 0;  // process CPU time of the steps (the fair measure on a shared machine)
};

ToyFit toy_fit(const ToyConfig& cfg, const ToyTarget& target);

// What the grid and the command report for a fitted policy.
struct ToyEval {
    std::vector<double> mode_mass;             // mass of q within 1.5 of each mode centre, modes ascending
    std::string mode_mass_method;              // "quadrature" (1-D) or "samples" (2-D, 1e5 policy samples)
    std::vector<double> mode_mass_quadrature;  // the same masses by quadrature (2-D: the cross-check)
    double rkl = 0, fkl = 0, js = 0;  // KL(q‖p̄), KL(p̄‖q), JS(q, p̄) against the normalised target
    std::string divergence_method;    // "quadrature 1-D ..." or "quadrature 2-D ..."
    double quad_mass = 0;             // ∫ q over the quadrature box
    double inverse_error = 0;         // worst round trip of the flow inverse on the box
    std::vector<double> base_mean, base_sigma;   // the base Gaussian's parameters
    std::vector<double> sample_mean, sample_sd;  // moments of q from the policy samples
};

// Evaluates params on the box [−L, L]^m: 1-D with step 1e-3, 2-D with step 0.02; L ≤ 0 picks
// max(8, 2 + 6·sqrt(alpha)) so a tempered target's tails stay inside. 1e5 policy samples (stream 2 of
// cfg.seed) give the sample moments and the 2-D masses.
ToyEval toy_evaluate(const ToyConfig& cfg, const ToyTarget& target, const float* params, double L = 0.0);

}  // namespace hsac::research
