#include "dist/message_bench.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "rl/clock.h"

namespace hsac::dist {

namespace {

constexpr int kTagBench = 40;

using rl::now_s;

// the next message of kTagBench from rank `from`, polled without sleeping
void take(const World& w, int from, std::vector<char>& b) {
    while (!w.poll_bytes(from, kTagBench, b)) w.progress();
}

Spread spread(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    Spread s;
    s.lo = v.front();
    s.hi = v.back();
    const std::size_t n = v.size();
    s.median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    return s;
}

}  // namespace

std::vector<MessageCost> message_costs(const World& w, const std::vector<std::size_t>& sizes, int reps,
                                       int count) {
    if (w.size() < 2) throw std::runtime_error("bench mpi: needs 2 MPI ranks (mpirun -n 2)");
    if (reps < 1 || count < 1) throw std::logic_error("message_costs: reps and count must be positive");
    std::vector<MessageCost> out;
    if (w.rank() > 1) return out;
    const bool lead = w.rank() == 0;
    const int peer = lead ? 1 : 0;
    std::vector<char> b;
    const char sync = 's';
    for (std::size_t bytes : sizes) {
        const std::vector<char> msg(std::max<std::size_t>(bytes, 1), 'm');
        std::vector<double> lat, ing, pst;
        const int trips = std::max(1, count);
        for (int rep = 0; rep < reps; rep++) {
            // latency: ping-pong, half the round trip
            const double t0 = now_s();
            for (int k = 0; k < trips; k++) {
                if (lead) {
                    w.send_bytes(peer, kTagBench, msg.data(), msg.size());
                    take(w, peer, b);
                } else {
                    take(w, peer, b);
                    w.send_bytes(peer, kTagBench, msg.data(), msg.size());
                }
            }
            lat.push_back((now_s() - t0) / (2.0 * trips) * 1e6);
            // ingest: rank 1 posts count messages, rank 0 reads them in
            if (lead) {
                w.send_bytes(peer, kTagBench, &sync, 1);
                take(w, peer, b);  // the first one starts the clock
                const double t1 = now_s();
                for (int k = 1; k < count; k++) take(w, peer, b);
                ing.push_back((now_s() - t1) / std::max(1, count - 1) * 1e6);
            } else {
                take(w, peer, b);
                for (int k = 0; k < count; k++) w.post_bytes(peer, kTagBench, msg);
                while (w.in_flight() > 0) w.progress();
            }
            // post: rank 0 posts count messages, until all are gone and rank 1 holds them
            if (lead) {
                const double t2 = now_s();
                for (int k = 0; k < count; k++) w.post_bytes(peer, kTagBench, msg);
                while (w.in_flight() > 0) w.progress();
                take(w, peer, b);
                pst.push_back((now_s() - t2) / count * 1e6);
            } else {
                for (int k = 0; k < count; k++) take(w, peer, b);
                w.send_bytes(peer, kTagBench, &sync, 1);
            }
        }
        if (!lead) continue;
        MessageCost c;
        c.bytes = msg.size();
        c.latency_us = spread(lat);
        c.ingest_us = spread(ing);
        c.post_us = spread(pst);
        c.ingest_mb_s = double(c.bytes) / c.ingest_us.median;  // bytes/us = MB/s
        c.post_mb_s = double(c.bytes) / c.post_us.median;
        out.push_back(c);
    }
    return out;
}

}  // namespace hsac::dist
