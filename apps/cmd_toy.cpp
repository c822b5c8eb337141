// `hsac toy`: the distribution-matching experiment of the paper's "Normalizing Flows and SAC"
// (algorithm.md §8). One cell from the command line, or the paper's whole figure grid (--grid) with
// an SVG figure, a CSV of the densities and a JSON summary per cell.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/svg.h"
#include "research/toy.h"
#include "rl/config_range.h"
#include "rl/rng.h"
#include "run/files.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

using research::ToyConfig;

struct CellResult {
    ToyConfig cfg;
    research::ToyFit fit;
    research::ToyEval eval;
    double eval_seconds = 0;
};

std::string switch_label(const ToyConfig& c) {
    return std::string(c.switch_order == research::ToySwitchOrder::ReverseToForward ? "rev->fwd"
                                                                                    : "fwd->rev") +
           (c.switch_forward == research::ToyForwardEstimator::TargetSamples ? " (target)" : " (IS)");
}

// a short column title for a cell's objective
std::string objective_title(const ToyConfig& c) {
    switch (c.objective) {
        case research::ToyObjective::ReverseKl:
            return "reverse KL (SAC)";
        case research::ToyObjective::ForwardKl:
            return "forward KL, IS";
        case research::ToyObjective::ForwardKlTarget:
            return "forward KL, target samples";
        case research::ToyObjective::Js:
            return "Jensen-Shannon, IS";
        case research::ToyObjective::Switch:
            return "switch " + switch_label(c);
    }
    return "?";
}

CellResult run_cell(const ToyConfig& cfg) {
    CellResult r;
    r.cfg = cfg;
    const research::ToyTarget target = research::toy_target_make(cfg.dim, cfg.alpha);
    r.fit = research::toy_fit(cfg, target);
    const auto t0 = std::chrono::steady_clock::now();
    r.eval = research::toy_evaluate(cfg, target, r.fit.params.data());
    r.eval_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

nlohmann::json cell_json(const CellResult& r) {
    const ToyConfig& c = r.cfg;
    const research::ToyTarget target = research::toy_target_make(c.dim, c.alpha);
    nlohmann::json j = {{"policy", research::toy_policy_name(c.policy)},
                        {"objective", research::toy_objective_name(c.objective)},
                        {"dim", c.dim},
                        {"alpha", c.alpha},
                        {"seed", c.seed},
                        {"steps", c.steps},
                        {"batch", c.batch},
                        {"self_normalize", c.self_normalize},
                        {"log_std", c.log_std == research::ToyLogStd::Free ? "free" : "tanh"},
                        {"mode_centres", target.centres},
                        {"mode_mass", r.eval.mode_mass},
                        {"mode_mass_method", r.eval.mode_mass_method},
                        {"mode_mass_quadrature", r.eval.mode_mass_quadrature},
                        {"rkl", r.eval.rkl},
                        {"fkl", r.eval.fkl},
                        {"js", r.eval.js},
                        {"divergence_method", r.eval.divergence_method},
                        {"quad_mass", r.eval.quad_mass},
                        {"inverse_error", r.eval.inverse_error},
                        {"base_mean", r.eval.base_mean},
                        {"base_sigma", r.eval.base_sigma},
                        {"sample_mean", r.eval.sample_mean},
                        {"sample_sd", r.eval.sample_sd},
                        {"final_loss", r.fit.final_loss},
                        {"fit_seconds", r.fit.seconds},
                        {"fit_cpu_seconds", r.fit.cpu_seconds},
                        {"eval_seconds", r.eval_seconds},
                        {"params", r.fit.params}};
    if (c.objective == research::ToyObjective::Switch) {
        j["switch_order"] =
            c.switch_order == research::ToySwitchOrder::ReverseToForward ? "rev2fwd" : "fwd2rev";
        j["switch_fkl"] = c.switch_forward == research::ToyForwardEstimator::TargetSamples ? "target" : "is";
    }
    return j;
}

void print_cell(const CellResult& r) {
    const auto& e = r.eval;
    std::printf("%s / %s, %d-D, alpha %g, seed %llu: masses", research::toy_policy_name(r.cfg.policy),
                objective_title(r.cfg).c_str(), r.cfg.dim, r.cfg.alpha,
                static_cast<unsigned long long>(r.cfg.seed));
    for (double m : e.mode_mass) std::printf(" %.3f", m);
    std::printf(" (%s); RKL %.4f FKL %.4f JS %.4f; fit %.2f s\n", e.mode_mass_method.c_str(), e.rkl, e.fkl,
                e.js, r.fit.seconds);
}

// ---- the figure grid ----

struct Figure {
    std::string title;
    std::vector<std::string> col_titles;
    std::vector<std::vector<ToyConfig>> cells;  // [row][col]; rows: flow, gaussian (the paper's order)
};

std::vector<Figure> grid_figures(const ToyConfig& base, const std::vector<double>& alphas) {
    std::vector<Figure> figs;
    auto objectives = [&](int dim) {
        Figure f;
        f.title = std::to_string(dim) +
                  "-D target, alpha = 1: objectives (top: Gaussian + 3 radial flows, "
                  "bottom: Gaussian)";
        for (research::ToyPolicy p : {research::ToyPolicy::Flow, research::ToyPolicy::Gaussian}) {
            std::vector<ToyConfig> row;
            auto add = [&](research::ToyObjective o, research::ToyForwardEstimator fe) {
                ToyConfig c = base;
                c.policy = p;
                c.objective = o;
                c.dim = dim;
                c.alpha = 1.0;
                c.switch_order = research::ToySwitchOrder::ReverseToForward;
                c.switch_forward = fe;
                row.push_back(c);
            };
            add(research::ToyObjective::ReverseKl, research::ToyForwardEstimator::TargetSamples);
            add(research::ToyObjective::ForwardKl, research::ToyForwardEstimator::TargetSamples);
            add(research::ToyObjective::ForwardKlTarget, research::ToyForwardEstimator::TargetSamples);
            add(research::ToyObjective::Js, research::ToyForwardEstimator::TargetSamples);
            add(research::ToyObjective::Switch, research::ToyForwardEstimator::TargetSamples);
            add(research::ToyObjective::Switch, research::ToyForwardEstimator::PolicySamples);
            f.cells.push_back(row);
        }
        for (const auto& c : f.cells[0]) f.col_titles.push_back(objective_title(c));
        return f;
    };
    figs.push_back(objectives(1));
    figs.push_back(objectives(2));
    for (research::ToyObjective o :
         {research::ToyObjective::ReverseKl, research::ToyObjective::ForwardKlTarget}) {
        Figure f;
        f.title = std::string("1-D target p^(1/alpha): ") +
                  (o == research::ToyObjective::ReverseKl
                       ? "reverse KL (the SAC objective)"
                       : "forward KL with target samples (KL arguments swapped)") +
                  " over temperatures";
        for (research::ToyPolicy p : {research::ToyPolicy::Flow, research::ToyPolicy::Gaussian}) {
            std::vector<ToyConfig> row;
            for (double a : alphas) {
                ToyConfig c = base;
                c.policy = p;
                c.objective = o;
                c.dim = 1;
                c.alpha = a;
                row.push_back(c);
            }
            f.cells.push_back(row);
        }
        for (double a : alphas) {
            char buf[32];
            std::snprintf(buf, sizeof buf, "alpha = %g", a);
            f.col_titles.push_back(buf);
        }
        figs.push_back(f);
    }
    return figs;
}

// identical configs share one fit (the alpha = 1 columns repeat cells of the first figure)
std::string cell_key(const ToyConfig& c) {
    std::ostringstream s;
    s << research::toy_policy_name(c.policy) << '/' << research::toy_objective_name(c.objective) << '/'
      << c.dim << '/' << c.alpha << '/' << c.seed << '/' << c.steps << '/' << int(c.switch_order)
      << int(c.switch_forward) << '/' << c.self_normalize << int(c.log_std) << c.log_std_min << c.log_std_max;
    return s.str();
}

// densities of one cell on its plotting grid
struct CellPlot {
    std::vector<double> xs, ys;           // grid axes (ys empty in 1-D)
    std::vector<double> target, learned;  // exact densities, 1-D: per x; 2-D: [j·nx + i]
    std::vector<double> kde;              // 1-D: Gaussian KDE of policy samples (Scott's bandwidth)
};

CellPlot cell_plot(const CellResult& r) {
    const ToyConfig& c = r.cfg;
    const research::ToyTarget target = research::toy_target_make(c.dim, c.alpha);
    const research::ToyLayout l = research::toy_layout(c);
    const std::vector<double> p(r.fit.params.begin(), r.fit.params.end());
    CellPlot out;
    if (c.dim == 1) {
        const int n = 241;
        for (int i = 0; i < n; i++) out.xs.push_back(-6.0 + 12.0 * i / (n - 1));
        research::ToyWorkspace<double> ws(l, n);
        std::vector<double> lq(n), lp(n);
        research::toy_policy_log_density(lq.data(), ws, p.data(), out.xs.data(), c);
        research::toy_target_log_density(lp.data(), static_cast<double*>(nullptr), out.xs.data(), target, n);
        for (int i = 0; i < n; i++) {
            out.learned.push_back(std::exp(lq[i]));
            out.target.push_back(std::exp(lp[i]));
        }
        // KDE of 4000 policy samples, as the paper's seaborn figure
        const int ns = 4000;
        research::ToyWorkspace<double> wss(l, ns);
        std::vector<double> eps(ns), xs(ns);
        rl::RngStream rng(c.seed, 5);
        research::toy_normal_fill(eps.data(), rng, eps.size());
        research::toy_policy_sample(xs.data(), static_cast<double*>(nullptr), wss, p.data(), eps.data(), c);
        double s1 = 0, s2 = 0;
        for (double v : xs) {
            s1 += v;
            s2 += v * v;
        }
        const double sd = std::sqrt(std::max(1e-12, s2 / ns - (s1 / ns) * (s1 / ns)));
        const double bw = sd * std::pow(double(ns), -0.2);
        for (double x : out.xs) {
            double acc = 0;
            for (double v : xs) acc += std::exp(-0.5 * (x - v) * (x - v) / (bw * bw));
            out.kde.push_back(acc / (ns * bw * std::sqrt(2.0 * M_PI)));
        }
    } else {
        const int n = 73;
        for (int i = 0; i < n; i++) out.xs.push_back(-4.5 + 9.0 * i / (n - 1));
        out.ys = out.xs;
        const int B = n * n;
        std::vector<double> x(2 * std::size_t(B)), lq(B), lp(B);
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                x[std::size_t(j) * n + i] = out.xs[i];
                x[std::size_t(B) + std::size_t(j) * n + i] = out.ys[j];
            }
        research::ToyWorkspace<double> ws(l, B);
        research::toy_policy_log_density(lq.data(), ws, p.data(), x.data(), c);
        research::toy_target_log_density(lp.data(), static_cast<double*>(nullptr), x.data(), target, B);
        for (int k = 0; k < B; k++) {
            out.learned.push_back(std::exp(lq[k]));
            out.target.push_back(std::exp(lp[k]));
        }
    }
    return out;
}

constexpr const char* kBlue = "#1f77b4";
constexpr const char* kOrange = "#ff7f0e";

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
    char buf[96];
    std::snprintf(buf, sizeof buf, f, a, b, c);
    return buf;
}

// one panel at (x0, y0) of size w × h
void draw_panel(SvgDoc& svg, double x0, double y0, double w, double h, const CellResult& r,
                const CellPlot& pl) {
    const SvgStyle frame{"#888", 0.6, "", 1.0, ""};
    if (r.cfg.dim == 1) {
        double ymax = 0;
        for (double v : pl.target) ymax = std::max(ymax, v);
        for (double v : pl.learned) ymax = std::max(ymax, v);
        ymax *= 1.08;
        const double xlo = pl.xs.front(), xhi = pl.xs.back();
        auto px = [&](double x) { return x0 + (x - xlo) / (xhi - xlo) * w; };
        auto py = [&](double y) { return y0 + h - y / ymax * h; };
        // the target filled, the learned density on top, its sample KDE dashed
        std::vector<std::pair<double, double>> tp{{px(xlo), py(0)}}, lp, kp;
        for (std::size_t i = 0; i < pl.xs.size(); i++) {
            tp.push_back({px(pl.xs[i]), py(pl.target[i])});
            lp.push_back({px(pl.xs[i]), py(pl.learned[i])});
            kp.push_back({px(pl.xs[i]), py(pl.kde[i])});
        }
        tp.push_back({px(xhi), py(0)});
        svg.polyline(tp, {"", 0, kBlue, 0.35, ""}, true);
        svg.polyline(std::vector<std::pair<double, double>>(tp.begin() + 1, tp.end() - 1),
                     {kBlue, 1.2, "", 1, ""});
        svg.polyline(lp, {kOrange, 1.8, "", 1, ""});
        svg.polyline(kp, {"#7f3b00", 1.0, "", 1, "3,2"});
        svg.rect(x0, y0, w, h, frame);
        for (double t : {-4.0, -2.0, 0.0, 2.0, 4.0}) {
            svg.line(px(t), y0 + h, px(t), y0 + h + 3, frame);
            svg.text(px(t), y0 + h + 12, fmt("%g", t), 8, "middle", "#444");
        }
    } else {
        const int n = int(pl.xs.size());
        const double dpx = w / (n - 1), dpy = -h / (n - 1);
        double tmax = 0;
        for (double v : pl.target) tmax = std::max(tmax, v);
        svg.rect(x0, y0, w, h, frame);
        // the same absolute levels for both densities, as fractions of the target's peak
        for (double frac : {0.05, 0.25, 0.5, 0.75}) {
            const double lev = frac * tmax;
            svg.path(svg_contour_path(pl.target, n, n, lev, x0, dpx, y0 + h, dpy), {kBlue, 1.0, "", 1, ""});
            svg.path(svg_contour_path(pl.learned, n, n, lev, x0, dpx, y0 + h, dpy),
                     {kOrange, 1.5, "", 1, ""});
        }
        auto px = [&](double x) { return x0 + (x - pl.xs.front()) / (pl.xs.back() - pl.xs.front()) * w; };
        for (double t : {-4.0, -2.0, 0.0, 2.0, 4.0}) {
            svg.line(px(t), y0 + h, px(t), y0 + h + 3, frame);
            svg.text(px(t), y0 + h + 12, fmt("%g", t), 8, "middle", "#444");
        }
    }
    const auto& e = r.eval;
    std::string masses = "mass at -2 | +2:";
    for (std::size_t k = 0; k < e.mode_mass.size(); k++)
        masses += fmt(k ? " | %.2f" : " %.2f", e.mode_mass[k]);
    if (r.cfg.dim == 2) masses += " (samples)";
    svg.text(x0 + 2, y0 + h + 24, masses, 9, "start", "#000");
    svg.text(x0 + 2, y0 + h + 35, fmt("RKL %.3f  FKL %.3f  JS %.3f", e.rkl, e.fkl, e.js), 9, "start", "#000");
}

void write_grid(const std::string& dir, const ToyConfig& base, const std::vector<double>& alphas) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const std::vector<Figure> figs = grid_figures(base, alphas);
    std::map<std::string, CellResult> results;
    std::map<std::string, CellPlot> plots;
    nlohmann::json cells = nlohmann::json::array();
    double fit_total = 0;
    for (const auto& f : figs)
        for (const auto& row : f.cells)
            for (const auto& c : row) {
                const std::string key = cell_key(c);
                if (results.count(key)) continue;
                CellResult r = run_cell(c);
                print_cell(r);
                fit_total += r.fit.seconds;
                cells.push_back(cell_json(r));
                plots[key] = cell_plot(r);
                results[key] = std::move(r);
            }

    // the figure: one block per figure, rows flow and gaussian
    const double pw = 190, ph1 = 110, ph2 = 150, gapx = 18, gapy = 58, left = 70, top_pad = 40;
    std::size_t max_cols = 0;
    for (const auto& f : figs) max_cols = std::max(max_cols, f.cells[0].size());
    double height = 60;
    for (const auto& f : figs) height += top_pad + 2 * ((f.cells[0][0].dim == 1 ? ph1 : ph2) + gapy) + 10;
    const double width = left + double(max_cols) * (pw + gapx) + 10;
    SvgDoc svg(width, height);
    svg.text(
        10, 22,
        "hsac toy: policy densities (orange; dashed: KDE of policy samples) against the Gaussian-mixture "
        "target (blue), 10,000 Adam steps from N(1, 1)",
        13, "start", "#000", true);
    double y = 50;
    std::ofstream csv(dir + "/toy_densities.csv");
    csv << "figure,policy,objective,switch,dim,alpha,seed,x,y,target,learned,kde\n";
    csv.precision(7);
    for (std::size_t fi = 0; fi < figs.size(); fi++) {
        const Figure& f = figs[fi];
        const bool two_d = f.cells[0][0].dim == 2;
        const double ph = two_d ? ph2 : ph1;
        const double pwi = two_d ? ph2 : pw;
        svg.text(10, y + 12, f.title, 12, "start", "#000", true);
        y += top_pad;
        for (std::size_t ci = 0; ci < f.col_titles.size(); ci++)
            svg.text(left + double(ci) * (pw + gapx) + pwi / 2, y - 6, f.col_titles[ci], 9.5, "middle",
                     "#000", true);
        for (std::size_t ri = 0; ri < f.cells.size(); ri++) {
            svg.text(10, y + ph / 2, ri == 0 ? "flow" : "gaussian", 11, "start", "#000", true);
            for (std::size_t ci = 0; ci < f.cells[ri].size(); ci++) {
                const std::string key = cell_key(f.cells[ri][ci]);
                const CellResult& r = results.at(key);
                const CellPlot& pl = plots.at(key);
                draw_panel(svg, left + double(ci) * (pw + gapx), y, pwi, ph, r, pl);
                // the densities behind this panel
                const std::string sw =
                    r.cfg.objective == research::ToyObjective::Switch ? switch_label(r.cfg) : "";
                const std::size_t nx = pl.xs.size();
                for (std::size_t k = 0; k < pl.target.size(); k++) {
                    csv << fi << ',' << research::toy_policy_name(r.cfg.policy) << ','
                        << research::toy_objective_name(r.cfg.objective) << ',' << sw << ',' << r.cfg.dim
                        << ',' << r.cfg.alpha << ',' << r.cfg.seed << ',' << pl.xs[two_d ? k % nx : k] << ',';
                    if (two_d) csv << pl.ys[k / nx];
                    csv << ',' << pl.target[k] << ',' << pl.learned[k] << ',';
                    if (!two_d) csv << pl.kde[k];
                    csv << '\n';
                }
            }
            y += ph + gapy;
        }
        y += 10;
    }
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    std::ofstream(dir + "/toy_grid.svg") << svg.str();
    nlohmann::json summary = {{"cells", cells},          {"grid_seconds", total},
                              {"grid_cpu_seconds", cpu}, {"fit_seconds", fit_total},
                              {"alphas", alphas},        {"command", "hsac toy --grid"}};
    std::ofstream(dir + "/toy_summary.json") << summary.dump(1) << '\n';
    std::printf(
        "grid: %zu cells in %.2f s wall, %.2f s CPU (fits %.2f s wall); wrote %s/toy_grid.svg, "
        "toy_densities.csv, toy_summary.json\n",
        cells.size(), total, cpu, fit_total, dir.c_str());
}

std::vector<double> parse_reals(const std::string& text, const std::string& what) {
    std::vector<double> v;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) v.push_back(parse_real(item, what));
    if (v.empty()) throw UsageError("toy: " + what + " is empty");
    return v;
}

}  // namespace

int cmd_toy(int argc, char** argv, int first) {
    Args args(
        "toy",
        {{"policy", "P", "gaussian or flow (Gaussian + 3 radial flows)", "gaussian"},
         {"objective", "O",
          "rkl (reverse KL, the SAC objective), fkl (forward KL, importance-weighted policy samples), "
          "fkl_target (forward KL, target samples), js (Jensen-Shannon), switch (linear KL switch)",
          "rkl"},
         {"dim", "D", "target dimension: 1 or 2", "1"},
         {"alpha", "A", "temperature: the policy fits p^(1/alpha)", "1"},
         {"seed", "N", "random seed", "0"},
         {"steps", "N", "Adam steps", "10000"},
         {"batch", "N", "policy (and target) samples per step", "256"},
         {"lr", "X", "Adam learning rate of the base Gaussian", "1e-3"},
         {"flow-lr", "X", "Adam learning rate of the flows", "1e-3"},
         {"switch-order", "S", "rev2fwd (the paper's direction) or fwd2rev", "rev2fwd"},
         {"switch-fkl", "E", "the switch's forward-KL estimator: target or is", "target"},
         {"log-std", "K",
          "free (log sigma is the parameter, algorithm.md §8.3) or tanh (the policy head's tanh-rescaled "
          "log-std between --log-std-min and --log-std-max)",
          "free"},
         {"log-std-min", "X", "lower bound of the policy head's tanh-rescaled log-std", "-5"},
         {"log-std-max", "X", "upper bound of the policy head's tanh-rescaled log-std", "2"},
         {"snis", "", "self-normalised log Z for fkl/js (the RL case) instead of the exact one"},
         {"json", "", "print one JSON object as the last line"},
         {"grid", "", "run the paper's figure grid (1-D and 2-D objectives, temperature sweeps)"},
         {"alphas", "LIST", "temperatures of the grid's sweeps", "0.5,1,2,4,8"},
         {"out", "DIR", "where --grid writes toy_grid.svg, toy_densities.csv, toy_summary.json", "."}},
        argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Fits a policy to a fixed Gaussian-mixture target (algorithm.md §8) with\n"
                               "the training policy's kernels and reports the mass near each mode and\n"
                               "RKL, FKL and JS by quadrature. --grid runs the paper's whole figure.")
                        .c_str());
        return 0;
    }
    ToyConfig cfg;
    if (!research::toy_policy_parse(&cfg.policy, args.str("policy", "gaussian")))
        throw UsageError("toy: --policy must be gaussian or flow");
    if (!research::toy_objective_parse(&cfg.objective, args.str("objective", "rkl")))
        throw UsageError("toy: --objective must be rkl, fkl, fkl_target, js or switch");
    cfg.dim = int(args.integer("dim", 1, 1, 2));
    cfg.alpha = args.real("alpha", 1.0, 1e-3, 1e3);
    cfg.seed = std::uint64_t(args.integer("seed", 0, 0, (1LL << 62)));
    cfg.steps = int(args.integer("steps", 10000, 0, 100000000));
    cfg.batch = int(args.integer("batch", 256, 1, 1 << 20));
    cfg.lr = float(args.real("lr", 1e-3, 0, 10));
    cfg.flow_lr = float(args.real("flow-lr", 1e-3, 0, 10));
    const std::string so = args.str("switch-order", "rev2fwd");
    if (so != "rev2fwd" && so != "fwd2rev")
        throw UsageError("toy: --switch-order must be rev2fwd or fwd2rev");
    cfg.switch_order = so == "rev2fwd" ? research::ToySwitchOrder::ReverseToForward
                                       : research::ToySwitchOrder::ForwardToReverse;
    const std::string sf = args.str("switch-fkl", "target");
    if (sf != "target" && sf != "is") throw UsageError("toy: --switch-fkl must be target or is");
    cfg.switch_forward = sf == "target" ? research::ToyForwardEstimator::TargetSamples
                                        : research::ToyForwardEstimator::PolicySamples;
    cfg.self_normalize = args.flag("snis");
    const std::string ls = args.str("log-std", "free");
    if (ls != "free" && ls != "tanh") throw UsageError("toy: --log-std must be free or tanh");
    cfg.log_std = ls == "free" ? research::ToyLogStd::Free : research::ToyLogStd::TanhBounded;
    cfg.log_std_min = float(args.real("log-std-min", -5.0, -100, 100));
    cfg.log_std_max = float(args.real("log-std-max", 2.0, -100, 100));
    try {
        research::toy_config_check(cfg);
    } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
    }

    if (args.flag("grid")) {
        // every input checked before the first of the grid's fits
        const std::vector<double> alphas = parse_reals(args.str("alphas", "0.5,1,2,4,8"), "toy --alphas");
        for (double a : alphas)
            if (a < 1e-3 || a > 1e3)
                throw UsageError("toy --alphas: " + rl::config_number_text(a, false) +
                                 " is out of range [0.001, 1000]");
        const std::string dir = args.str("out", ".");
        if (run::path_exists(dir) && !run::is_directory(dir))
            throw UsageError("toy --out '" + dir + "': exists and is not a directory");
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        if (ec) throw UsageError("toy --out '" + dir + "': cannot create the directory: " + ec.message());
        write_grid(dir, cfg, alphas);
        return 0;
    }
    const CellResult r = run_cell(cfg);
    print_cell(r);
    if (args.flag("json")) std::printf("%s\n", cell_json(r).dump().c_str());
    return 0;
}

}  // namespace hsac::apps
