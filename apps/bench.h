// The `hsac bench` benchmarks, one function per kind (see cmd_bench.cpp for the table).
#pragma once

namespace hsac::apps {

int bench_dense(int argc, char** argv, int first);
int bench_env(int argc, char** argv, int first);
int bench_act(int argc, char** argv, int first);
int bench_update(int argc, char** argv, int first);
int bench_mpi(int argc, char** argv, int first);

}  // namespace hsac::apps
