#include "dist/world.h"

#include <cstdlib>
#include <stdexcept>
#include <unistd.h>

#include "run/input_error.h"

#if HSAC_MPI
#include <mpi.h>
#endif

namespace hsac::dist {

#if HSAC_MPI
struct World::Posted {
    int to = 0;
    std::vector<char> data;
    MPI_Request req = MPI_REQUEST_NULL;
};
#else
struct World::Posted {};
#endif

namespace {

int env_int(const char* name) {
    const char* v = std::getenv(name);
    if (!v || !*v) return 0;
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    return (*end == '\0' && n > 0 && n < 1 << 30) ? static_cast<int>(n) : 0;
}

std::string host_name() {
    char buf[256] = {};
    if (::gethostname(buf, sizeof buf - 1) != 0) return "?";
    return buf;
}

}  // namespace

int launched_size() {
    for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
        if (const int n = env_int(name)) return n;
    return 1;
}

#if HSAC_MPI

bool mpi_built() {
    return true;
}

World::World() : host_(host_name()) {
    if (launched_size() <= 1) return;
    int provided = 0;
    if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS)
        throw std::runtime_error("MPI_Init_thread failed");
    initialised_ = true;
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    char name[MPI_MAX_PROCESSOR_NAME] = {};
    int len = 0;
    if (MPI_Get_processor_name(name, &len) == MPI_SUCCESS && len > 0) host_.assign(name, std::size_t(len));
}

World::~World() {
    if (!initialised_ || !finalize_) return;
    for (auto& p : posted_) MPI_Wait(&p->req, MPI_STATUS_IGNORE);
    MPI_Finalize();
}

void World::post_bytes(int to, int tag, std::vector<char> data) const {
    if (!initialised_) throw std::logic_error("dist::World::post_bytes outside MPI");
    progress();
    auto p = std::make_unique<Posted>();
    p->to = to;
    p->data = std::move(data);
    MPI_Isend(p->data.data(), static_cast<int>(p->data.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD, &p->req);
    posted_.push_back(std::move(p));
}

void World::progress() const {
    for (std::size_t k = 0; k < posted_.size();) {
        int done = 0;
        if (MPI_Test(&posted_[k]->req, &done, MPI_STATUS_IGNORE) != MPI_SUCCESS || done) {
            posted_[k] = std::move(posted_.back());
            posted_.pop_back();
        } else {
            k++;
        }
    }
}

void World::forget(int to) const {
    for (std::size_t k = 0; k < posted_.size();) {
        if (posted_[k]->to == to) {
            forgotten_.push_back(std::move(posted_[k]));
            posted_[k] = std::move(posted_.back());
            posted_.pop_back();
        } else {
            k++;
        }
    }
}

bool World::send(int to, const nlohmann::json& msg) const {
    if (!initialised_) throw std::logic_error("dist::World::send outside MPI");
    const std::string text = msg.dump();
    return MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, to, 0, MPI_COMM_WORLD) ==
           MPI_SUCCESS;
}

std::optional<nlohmann::json> World::poll(int& from) const {
    if (!initialised_) throw std::logic_error("dist::World::poll outside MPI");
    int flag = 0;
    MPI_Status st;
    if (MPI_Iprobe(MPI_ANY_SOURCE, 0, MPI_COMM_WORLD, &flag, &st) != MPI_SUCCESS || !flag)
        return std::nullopt;
    int count = 0;
    MPI_Get_count(&st, MPI_CHAR, &count);
    std::string text(static_cast<std::size_t>(count), '\0');
    if (MPI_Recv(text.data(), count, MPI_CHAR, st.MPI_SOURCE, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE) !=
        MPI_SUCCESS)
        return std::nullopt;
    from = st.MPI_SOURCE;
    nlohmann::json msg = nlohmann::json::parse(text, nullptr, false);
    if (msg.is_discarded() || !msg.is_object()) return std::nullopt;  // not ours: dropped
    return msg;
}

bool World::send_bytes(int to, int tag, const void* data, std::size_t n) const {
    if (!initialised_) throw std::logic_error("dist::World::send_bytes outside MPI");
    return MPI_Send(data, static_cast<int>(n), MPI_BYTE, to, tag, MPI_COMM_WORLD) == MPI_SUCCESS;
}

bool World::poll_bytes(int from, int tag, std::vector<char>& out) const {
    if (!initialised_) throw std::logic_error("dist::World::poll_bytes outside MPI");
    int flag = 0;
    MPI_Status st;
    if (MPI_Iprobe(from, tag, MPI_COMM_WORLD, &flag, &st) != MPI_SUCCESS || !flag) return false;
    int count = 0;
    MPI_Get_count(&st, MPI_BYTE, &count);
    out.resize(static_cast<std::size_t>(count));
    return MPI_Recv(out.data(), count, MPI_BYTE, from, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE) == MPI_SUCCESS;
}

#else

bool mpi_built() {
    return false;
}

World::World() : host_(host_name()) {
    if (launched_size() > 1)
        throw run::InputError("launched on " + std::to_string(launched_size()) +
                              " MPI ranks, but this hsac was built without MPI (HSAC_MPI=OFF: install "
                              "libopenmpi-dev and reconfigure); every rank would run the whole command");
}

World::~World() = default;

bool World::send(int, const nlohmann::json&) const {
    throw std::logic_error("dist::World::send without MPI");
}

std::optional<nlohmann::json> World::poll(int&) const {
    throw std::logic_error("dist::World::poll without MPI");
}

bool World::send_bytes(int, int, const void*, std::size_t) const {
    throw std::logic_error("dist::World::send_bytes without MPI");
}

bool World::poll_bytes(int, int, std::vector<char>&) const {
    throw std::logic_error("dist::World::poll_bytes without MPI");
}

void World::post_bytes(int, int, std::vector<char>) const {
    throw std::logic_error("dist::World::post_bytes without MPI");
}

void World::progress() const {}

void World::forget(int) const {}
#endif

}  // namespace hsac::dist
