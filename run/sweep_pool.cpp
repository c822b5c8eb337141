#include "run/sweep_pool.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <sched.h>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <thread>
#include <unistd.h>

#include "rl/clock.h"
#include "run/files.h"

#include <sys/prctl.h>
#include <sys/wait.h>

namespace hsac::run {

namespace {

using rl::now_s;

// this process's environment without an MPI launcher's variables: a seed's training is a process
// of its own, never a rank of the sweep's job (it would try to join it)
std::vector<std::string> child_environment() {
    std::vector<std::string> env;
    for (char** e = environ; e && *e; e++) {
        const std::string_view v(*e);
        if (v.starts_with("OMPI_") || v.starts_with("PMIX_") || v.starts_with("PMI_")) continue;
        env.emplace_back(v);
    }
    return env;
}

// starts `hsac train` for one seed; returns its pid
pid_t seed_spawn(const SweepSpec& spec, const SweepSeed& s, int devnull, std::vector<std::string>& env) {
    if (!s.resume) make_dirs(s.dir);
    std::vector<std::string> a = {"hsac"};
    for (auto& x : seed_train_args(spec, s)) a.push_back(std::move(x));
    std::vector<char*> argv;
    for (auto& x : a) argv.push_back(x.data());
    argv.push_back(nullptr);
    std::vector<char*> envp;
    for (auto& x : env) envp.push_back(x.data());
    envp.push_back(nullptr);
    const std::string log = s.dir + "/train.log";
    // a resumed seed keeps the log of its first part
    const int fd =
        ::open(log.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (s.resume ? O_APPEND : O_TRUNC), 0644);
    if (fd < 0) throw std::runtime_error("cannot create '" + log + "': " + std::strerror(errno));
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        const int err = errno;
        ::close(fd);
        throw std::runtime_error(std::string("fork: ") + std::strerror(err));
    }
    if (pid == 0) {
        // the child: only async-signal-safe calls until exec
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != parent) ::_exit(127);
        ::dup2(devnull, 0);
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        ::execve("/proc/self/exe", argv.data(), envp.data());
        const char msg[] = "hsac sweep: cannot exec /proc/self/exe\n";
        [[maybe_unused]] const ssize_t n = ::write(2, msg, sizeof msg - 1);
        ::_exit(127);
    }
    ::close(fd);
    return pid;
}

}  // namespace

int default_jobs() {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (::sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
    return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::vector<std::string> seed_train_args(const SweepSpec& spec, const SweepSeed& s) {
    std::vector<std::string> a = {"train"};
    if (s.resume) {
        a.insert(a.end(), {"--resume", s.dir, "--quiet", "--set", "threads=" + std::to_string(spec.threads)});
        return a;
    }
    a.insert(a.end(), {"--env", spec.env, "--preset", spec.preset, "--seed", std::to_string(s.seed), "--out",
                       s.dir, "--quiet"});
    for (const auto& kv : spec.child_sets) a.insert(a.end(), {"--set", kv});
    return a;
}

SeedPool::SeedPool(const SweepSpec& spec)
    : spec_(spec), devnull_(::open("/dev/null", O_RDONLY | O_CLOEXEC)), env_(child_environment()) {
    if (devnull_ < 0) throw std::runtime_error(std::string("cannot open /dev/null: ") + std::strerror(errno));
}

SeedPool::~SeedPool() {
    kill_all();
    ::close(devnull_);
}

void SeedPool::start(SweepSeed& s) {
    s.pid = seed_spawn(spec_, s, devnull_, env_);
    s.status = SeedStatus::Running;
    s.ran = true;
    children_[s.pid] = &s;
}

SweepSeed* SeedPool::reap(int& wait_status) {
    while (!children_.empty()) {
        int status = 0;
        const pid_t pid = ::waitpid(-1, &status, WNOHANG);
        if (pid < 0 && errno == EINTR) continue;
        if (pid < 0) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
        if (pid == 0) return nullptr;
        const auto it = children_.find(pid);
        if (it == children_.end()) continue;  // not a training of this pool
        SweepSeed* s = it->second;
        children_.erase(it);
        s->pid = -1;
        wait_status = status;
        return s;
    }
    return nullptr;
}

void SeedPool::kill_all() {
    for (const auto& [pid, s] : children_) ::kill(pid, SIGKILL);
    for (const auto& [pid, s] : children_) {
        while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
        }
        s->pid = -1;
    }
    children_.clear();
}

void sweep_pool_run(std::vector<SweepSeed>& seeds, const SweepSpec& spec, const PoolHooks& hooks) {
    SeedPool pool(spec);
    std::size_t next = 0;
    double last_progress = 0;
    auto pending = [&] {
        while (next < seeds.size() && seeds[next].status != SeedStatus::Pending) next++;
        return next < seeds.size();
    };
    while (true) {
        while (pool.running() < spec.jobs && pending()) pool.start(seeds[next]);
        if (pool.running() == 0) return;
        int status = 0;
        SweepSeed* s = pool.reap(status);
        if (!s) {
            if (now_s() - last_progress >= 1.0) {
                if (hooks.on_progress) hooks.on_progress();
                last_progress = now_s();
            }
            ::usleep(20000);
            continue;
        }
        hooks.on_exit(*s, status);
        if (s->status == SeedStatus::Pending) next = std::min(next, std::size_t(s - seeds.data()));
        if (hooks.on_progress) hooks.on_progress();
        last_progress = now_s();
    }
}

std::string file_tail(const std::string& path, int n) {
    std::string text;
    try {
        text = read_file(path);
    } catch (const std::exception&) {
        return "  (no log at " + path + ")\n";
    }
    // a progress line is \r-separated; keep only what a terminal would show
    for (char& c : text)
        if (c == '\r') c = '\n';
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        if (line.find_first_not_of(" \t") != std::string::npos) lines.push_back(line);
    std::string out;
    for (std::size_t k = lines.size() > std::size_t(n) ? lines.size() - std::size_t(n) : 0; k < lines.size();
         k++)
        out += "  | " + lines[k] + "\n";
    return out.empty() ? "  (empty log)\n" : out;
}

}  // namespace hsac::run
