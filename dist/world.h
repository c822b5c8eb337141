// The MPI world of one `hsac` process (DESIGN.md §2, the distributed layer). Design note:
//
//   launched_size()  the world size a launcher announced in the environment (OpenMPI's
//                    OMPI_COMM_WORLD_SIZE, Hydra/PMI's PMI_SIZE): 1 outside mpirun. Read without
//                    touching MPI, so a plain `hsac sweep` never initialises it.
//   World            MPI_Init_thread (serialized: the trainer's act and commit nodes call
//                    it from pool threads, never at once) only when launched_size() > 1; errors are returned,
//                    not fatal (MPI_ERRORS_RETURN), so a lost peer is the caller's to handle (run
//                    under `mpirun --enable-recovery` for the job to outlive a dead rank); finalised
//                    by the destructor unless a peer was lost (abandon). A build without MPI (HSAC_MPI off)
//                    refuses a launch of more than one rank: every rank would run the whole command into the
//                    same directory.
//   messages         one JSON object each: the control traffic of a sweep (assignments, results,
//                    heartbeats) is a few hundred bytes a second, so the format is for reading, not
//                    for speed.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hsac::dist {

// the ranks the launcher started (1 outside one)
int launched_size();

// whether this binary was built with MPI (HSAC_MPI)
bool mpi_built();

class World {
public:
    // run::InputError when launched on several ranks by a binary built without MPI
    World();
    ~World();
    World(const World&) = delete;
    World& operator=(const World&) = delete;

    int rank() const { return rank_; }

    int size() const { return size_; }

    // this rank's machine (MPI_Get_processor_name; the host name outside MPI)
    const std::string& host() const { return host_; }

    // sends one message (blocking until buffered: small messages go eagerly); false when the peer
    // is gone
    bool send(int to, const nlohmann::json& msg) const;
    // one message that has arrived from any rank, without waiting; `from` is its sender
    std::optional<nlohmann::json> poll(int& from) const;

    // raw bytes with a tag ≥ 1 (tag 0 is the JSON messages'): the bulk traffic of MPI actors
    bool send_bytes(int to, int tag, const void* data, std::size_t n) const;
    // the same without waiting: the bytes are kept until MPI is done with them (progress, flush),
    // so two ranks that post to each other never wait on each other
    void post_bytes(int to, int tag, std::vector<char> data) const;
    // frees the posted messages that have gone
    void progress() const;

    // posted messages not yet gone (after progress)
    std::size_t in_flight() const { return posted_.size(); }

    // gives up on rank `to`'s posted messages (a lost peer): their buffers live on, never waited for
    void forget(int to) const;
    // a message of `tag` from rank `from` if one has arrived, into out (resized to it)
    bool poll_bytes(int from, int tag, std::vector<char>& out) const;

    // a rank was lost: end without MPI_Finalize, whose closing fence waits for every rank of the
    // job, the dead one too (seen with OpenMPI 4.1.4 here; mpirun --enable-recovery still exits 0)
    void abandon() const { finalize_ = false; }

private:
    int rank_ = 0, size_ = 1;
    struct Posted;
    bool initialised_ = false;
    mutable std::vector<std::unique_ptr<Posted>> posted_, forgotten_;
    mutable bool finalize_ = true;
    std::string host_;
};

}  // namespace hsac::dist
