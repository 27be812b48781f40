#pragma once
/// \file
/// The messages between rank 0 and the other ranks of kiln-render-mpi (docs/multi-gpu.md), and the
/// reduction of the accumulation buffers. Only the kiln-render-mpi target includes this (it needs
/// <mpi.h>).
///
/// Protocol: a worker sends kTagRequest (its cumulative counters) whenever it is free; rank 0 answers
/// each request with kTagBatch [s0, s1) (render those samples, then request again), or keeps it
/// pending while there is no work. A pending worker also obeys kTagReduce (join one reduction, keep
/// waiting) and kTagStop (leave). Every worker is pending whenever rank 0 is outside a pass.

#include "format/status.h"
#include "runtime/app/backend.h"

#include <mpi.h>

#include <cstdint>
#include <vector>

namespace kiln::app::mpi {

enum Tag : int { kTagRequest = 1, kTagBatch = 2, kTagReduce = 3, kTagStop = 4 };

/// A worker's cumulative counters, sent with every request.
struct Counters {
    uint64_t samples = 0, rays = 0, nonfinite = 0;
};

/// Status of an MPI call (the communicator returns errors: MPI_ERRORS_RETURN).
Status check(int rc, const char* what);

/// Waits for a message of `tag` (or MPI_ANY_TAG) from `source` (or MPI_ANY_SOURCE), polling with
/// short sleeps rather than spinning a core that a CPU renderer on the same machine needs.
Status wait_message(int source, int tag, MPI_Status& status);

/// Every rank: sums the radiance and AOV buffers of `local` to rank 0 in double (MaterialId by
/// max). On rank 0 `out` receives the totals, one vector per buffer in AccumulationState order
/// (radiance, then each AOV; empty where an AOV is off); other ranks leave it empty.
Status reduce_sums(const RenderBackend& local, bool root, std::vector<std::vector<double>>& out);

} // namespace kiln::app::mpi
