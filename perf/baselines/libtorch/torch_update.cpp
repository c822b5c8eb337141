// The Hybrid SAC update of `hsac bench update --single-pass` in libtorch (C++), line for line the
// update of perf/baselines/torch_update.py (CleanRL's SAC structure), so that the PyTorch number can
// be split into "Python and dispatch overhead" and "libtorch's kernels".
//
//     apt-get install libtorch-dev   # Debian 12: libtorch 1.13 (not needed by the build or the tests)
//     cmake -S perf/baselines/libtorch -B build-libtorch -DCMAKE_BUILD_TYPE=Release
//     cmake --build build-libtorch -j1
//     env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OPENBLAS_NUM_THREADS=1 build-libtorch/torch_update
//         --threads 1 [--json]   # (one command; a trailing backslash here would continue the comment)
//
// Debian's libtorch does its GEMMs in OpenBLAS (pthreads build), whose thread count is read from
// OPENBLAS_NUM_THREADS when the library loads, independently of torch::set_num_threads (OpenMP, the
// elementwise kernels). Set both, as for the Python script. libtorch allocates every activation and
// gradient afresh: with glibc's default malloc tuning a fresh process returns the 256 KiB blocks to
// the kernel and page-faults them back on every update (~40 % of the time at 2×256, batch 256), so
// perf/baselines/compare_update.sh runs both baselines with MALLOC_MMAP_THRESHOLD_=33554432
// MALLOC_TRIM_THRESHOLD_=268435456.
//
// One update, with B = batch, K = discrete actions, C = K parameters (one per discrete action),
// obs + C critic inputs, K critic outputs, K + 2C actor outputs, hidden widths --hidden:
//   - target: actor forward on s2 (no grad), both target critics forward on [s2, b2], the exact
//     discrete expectation of min(Q1', Q2') − αc·ℓ − αd·log π; y = r + γ(1 − done)·v;
//   - critics: Q1 and Q2 forward on [s, a_c] (the stored parameters), gather at a_d, the sum of the
//     two half mean squared errors, backward through both, one Adam step over both;
//   - actor: actor forward on s (fresh ε), Q1 and Q2 forward on [s, b] and backward through them into
//     the actor (the critics' parameter gradients are computed too and discarded, as in CleanRL),
//     one joint objective (discrete part exact, continuous part weighted by the held π), one Adam step;
//   - temperatures: log αd and log αc against the discrete and continuous entropies, one Adam step;
//   - Polyak averaging (τ = 0.005) of both target critics.
// That is 8 network forwards (actor 2, critics 4, target critics 2) and 5 network backwards (Q1 and
// Q2 for the critic loss; Q1, Q2 and the actor for the policy loss), all at batch B, and three Adam
// steps: the same networks, passes, shapes and ops as the Python script.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <dlfcn.h>
#include <numbers>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace {

// the kernel family the process's OpenBLAS picked (libtorch's GEMMs), looked up at run time so the
// baseline also builds against a libtorch with another BLAS
std::string openblas_core() {
    using Fn = char* (*)();
    const auto fn = reinterpret_cast<Fn>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
    return fn ? std::string(fn()) : std::string("no OpenBLAS symbol in the process");
}

torch::nn::Sequential mlp(int64_t in, const std::vector<int64_t>& hidden, int64_t out) {
    torch::nn::Sequential net;
    int64_t d = in;
    for (int64_t h : hidden) {
        net->push_back(torch::nn::Linear(d, h));
        net->push_back(torch::nn::ReLU());
        d = h;
    }
    net->push_back(torch::nn::Linear(d, out));
    return net;
}

struct ActorOut {
    torch::Tensor b, ell, logp, p;
};

class ActorImpl : public torch::nn::Module {
public:
    ActorImpl(int64_t obs, int64_t k, int64_t c, const std::vector<int64_t>& hidden,
              double log_std_min = -5.0, double log_std_max = 2.0)
        : k_(k), c_(c), lo_(log_std_min), hi_(log_std_max) {
        net_ = register_module("net", mlp(obs, hidden, k + 2 * c));
    }

    ActorOut forward(const torch::Tensor& s) {
        torch::Tensor out = net_->forward(s);
        torch::Tensor logits = out.slice(1, 0, k_);
        torch::Tensor mean = out.slice(1, k_, k_ + c_);
        torch::Tensor raw = out.slice(1, k_ + c_);
        torch::Tensor rho = lo_ + 0.5 * (hi_ - lo_) * (torch::tanh(raw) + 1);
        torch::Tensor eps = torch::randn_like(mean);
        torch::Tensor u = mean + rho.exp() * eps;
        torch::Tensor b = torch::tanh(u);
        // eps-form Gaussian plus the stable squash term, per parameter (one per discrete action);
        // rsub is what Python's `scalar - tensor` calls (C++'s operator- would fill a tensor first)
        torch::Tensor ell = -0.5 * eps.pow(2) - 0.5 * std::log(2 * std::numbers::pi) - rho -
                            2 * (torch::rsub(u, std::log(2.0)) - torch::softplus(-2 * u));
        torch::Tensor logp = torch::log_softmax(logits, -1);
        return {b, ell, logp, logp.exp()};
    }

private:
    int64_t k_, c_;
    double lo_, hi_;
    torch::nn::Sequential net_{nullptr};
};

TORCH_MODULE(Actor);

struct Args {
    int64_t obs = 9, discrete = 3, batch = 256;
    std::string hidden = "256,256";
    int threads = 1, reps = 5, updates = 40;
    bool json = false;
};

[[noreturn]] void usage(int rc) {
    std::fprintf(
        rc == 0 ? stdout : stderr,
        "usage: torch_update [--obs N] [--discrete K] [--hidden W,W] [--batch B] [--threads T]\n"
        "                    [--reps N] [--updates N] [--json]\n"
        "The update of `hsac bench update --single-pass` in libtorch; the flags, output and JSON of\n"
        "perf/baselines/torch_update.py (defaults: obs 9, K 3, hidden 256,256, batch 256, threads 1,\n"
        "reps 5, updates 40 per repetition).\n");
    std::exit(rc);
}

Args parse(int argc, char** argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        std::string flag = argv[i], value;
        if (flag == "--help" || flag == "-h") usage(0);
        if (flag == "--json") {
            a.json = true;
            continue;
        }
        if (auto eq = flag.find('='); eq != std::string::npos) {
            value = flag.substr(eq + 1);
            flag = flag.substr(0, eq);
        } else if (i + 1 < argc) {
            value = argv[++i];
        } else {
            std::fprintf(stderr, "torch_update: %s needs a value\n", flag.c_str());
            usage(2);
        }
        char* end = nullptr;
        long n = std::strtol(value.c_str(), &end, 10);
        bool numeric = !value.empty() && *end == '\0' && n > 0;
        if (flag == "--hidden") {
            a.hidden = value;
            continue;
        }
        if (!numeric) {
            std::fprintf(stderr, "torch_update: %s wants a positive integer, got '%s'\n", flag.c_str(),
                         value.c_str());
            usage(2);
        }
        if (flag == "--obs") {
            a.obs = n;
        } else if (flag == "--discrete") {
            a.discrete = n;
        } else if (flag == "--batch") {
            a.batch = n;
        } else if (flag == "--threads") {
            a.threads = static_cast<int>(n);
        } else if (flag == "--reps") {
            a.reps = static_cast<int>(n);
        } else if (flag == "--updates") {
            a.updates = static_cast<int>(n);
        } else {
            std::fprintf(stderr, "torch_update: unknown option %s\n", flag.c_str());
            usage(2);
        }
    }
    return a;
}

std::vector<int64_t> parse_hidden(const std::string& text) {
    std::vector<int64_t> widths;
    size_t start = 0;
    while (start <= text.size()) {
        size_t comma = text.find(',', start);
        if (comma == std::string::npos) comma = text.size();
        std::string item = text.substr(start, comma - start);
        char* end = nullptr;
        long w = std::strtol(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || w <= 0) {
            std::fprintf(stderr, "torch_update: --hidden wants widths like 256,256, got '%s'\n",
                         text.c_str());
            std::exit(2);
        }
        widths.push_back(w);
        start = comma + 1;
    }
    return widths;
}

// statistics.median: the middle value, or the mean of the two middle values
double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    size_t n = v.size();
    return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<torch::Tensor> concat(std::vector<torch::Tensor> a, const std::vector<torch::Tensor>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

}  // namespace

int main(int argc, char** argv) {
    const Args a = parse(argc, argv);
    torch::set_num_threads(a.threads);
    torch::manual_seed(0);
    const std::vector<int64_t> hidden = parse_hidden(a.hidden);
    const int64_t K = a.discrete, C = a.discrete, B = a.batch;
    Actor actor(a.obs, K, C, hidden);
    torch::nn::Sequential q1 = mlp(a.obs + C, hidden, K), q2 = mlp(a.obs + C, hidden, K);
    torch::nn::Sequential q1t = mlp(a.obs + C, hidden, K), q2t = mlp(a.obs + C, hidden, K);
    {
        // load_state_dict: the Sequentials hold parameters only (Linear, ReLU), no buffers
        torch::NoGradGuard no_grad;
        for (auto [net, tgt] : {std::pair{q1, q1t}, std::pair{q2, q2t}}) {
            std::vector<torch::Tensor> src = net->parameters(), dst = tgt->parameters();
            for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
        }
    }
    torch::Tensor log_ad = torch::zeros({1}, torch::requires_grad());
    torch::Tensor log_ac = torch::zeros({1}, torch::requires_grad());
    torch::optim::Adam opt_q(concat(q1->parameters(), q2->parameters()), torch::optim::AdamOptions(3e-4));
    torch::optim::Adam opt_pi(actor->parameters(), torch::optim::AdamOptions(3e-4));
    torch::optim::Adam opt_a(std::vector<torch::Tensor>{log_ad, log_ac}, torch::optim::AdamOptions(3e-4));
    const double target_d = 0.291, target_c = -1.0, gamma = 0.99, tau = 0.005;

    torch::Tensor s = torch::rand({B, a.obs}) * 2 - 1, s2 = torch::rand({B, a.obs}) * 2 - 1;
    torch::Tensor ac = torch::rand({B, C}) * 2 - 1;
    torch::Tensor ad = torch::arange(B) % K;
    torch::Tensor r = torch::rand({B}) * 2 - 1, term = (torch::arange(B) % 17 == 0).to(torch::kFloat);

    auto update = [&] {
        torch::Tensor ad_ = log_ad.exp().detach(), ac_ = log_ac.exp().detach();
        torch::Tensor y;
        {
            torch::NoGradGuard no_grad;
            auto [b2, ell2, logp2, p2] = actor->forward(s2);
            torch::Tensor x2 = torch::cat({s2, b2}, 1);
            torch::Tensor qmin = torch::min(q1t->forward(x2), q2t->forward(x2));
            torch::Tensor v = (p2 * (qmin - ac_ * ell2 - ad_ * logp2)).sum(1);
            y = r + gamma * torch::rsub(term, 1) * v;
        }
        torch::Tensor x = torch::cat({s, ac}, 1);
        torch::Tensor qa1 = q1->forward(x).gather(1, ad.unsqueeze(1)).squeeze(1);
        torch::Tensor qa2 = q2->forward(x).gather(1, ad.unsqueeze(1)).squeeze(1);
        torch::Tensor lq = 0.5 * (qa1 - y).pow(2).mean() + 0.5 * (qa2 - y).pow(2).mean();
        opt_q.zero_grad();
        lq.backward();
        opt_q.step();
        auto [b, ell, logp, p] = actor->forward(s);
        torch::Tensor xs = torch::cat({s, b}, 1);
        torch::Tensor qhat = torch::min(q1->forward(xs), q2->forward(xs));
        // one joint objective: p weights the continuous terms (held constant there), exact discrete part
        torch::Tensor j =
            (p * (ad_ * logp - qhat.detach())).sum(1) + (p.detach() * (ac_ * ell - qhat)).sum(1);
        opt_pi.zero_grad();
        j.mean().backward();
        opt_pi.step();
        torch::Tensor hd = -(p.detach() * logp.detach()).sum(1).mean();
        torch::Tensor hc = (p.detach() * (-ell.detach())).sum(1).mean();
        torch::Tensor la = log_ad * (hd - target_d) + log_ac * (hc - target_c);
        opt_a.zero_grad();
        la.backward();
        opt_a.step();
        {
            torch::NoGradGuard no_grad;
            for (auto [net, tgt] : {std::pair{q1, q1t}, std::pair{q2, q2t}}) {
                std::vector<torch::Tensor> src = net->parameters(), dst = tgt->parameters();
                for (size_t i = 0; i < src.size(); ++i) dst[i].mul_(1 - tau).add_(src[i], tau);
            }
        }
    };

    for (int i = 0; i < 5; ++i) update();
    std::vector<double> rates;
    for (int rep = 0; rep < a.reps; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < a.updates; ++i) update();
        std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;
        rates.push_back(a.updates / dt.count());
    }
    const double med = median(rates);
    const auto [lo, hi] = std::minmax_element(rates.begin(), rates.end());
    const std::string core = openblas_core();
    std::printf(
        "libtorch %d.%d.%d: %.1f updates/s [%.1f, %.1f] (median of %d, threads %d, batch %lld, hidden %s, "
        "OpenBLAS core %s)\n",
        TORCH_VERSION_MAJOR, TORCH_VERSION_MINOR, TORCH_VERSION_PATCH, med, *lo, *hi, a.reps, a.threads,
        static_cast<long long>(B), a.hidden.c_str(), core.c_str());
    if (a.json) {
        std::printf(
            "{\"updates_per_s\": %.17g, \"range\": [%.17g, %.17g], \"threads\": %d, \"openblas_core\": "
            "\"%s\"}\n",
            med, *lo, *hi, a.threads, core.c_str());
    }
    return 0;
}
