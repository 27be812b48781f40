#pragma once
/// \file
/// The processes one render runs in. kiln-render links render_group_single.cpp: one process, which
/// may drive every GPU of the machine (`--gpus all`, runtime/app/multi_device.h). kiln-render-mpi
/// links render_group_mpi.cpp instead: the ranks of an MPI job, rank 0 handing out sample batches,
/// reducing the sums and writing the outputs (docs/multi-gpu.md). render_main.cpp is the same file
/// in both, so the plain binary carries no MPI library.

#include "format/status.h"
#include "runtime/app/backend.h"

#include <memory>
#include <string>

namespace kiln::app {

class RenderGroup {
  public:
    /// kiln-render-mpi: MPI_Init_thread (main thread calls MPI only) and MPI_ERRORS_RETURN.
    RenderGroup(int& argc, char**& argv);
    /// kiln-render-mpi: MPI_Finalize.
    ~RenderGroup();
    RenderGroup(const RenderGroup&) = delete;
    RenderGroup& operator=(const RenderGroup&) = delete;

    int rank() const { return rank_; }
    int size() const { return size_; }
    /// Rank 0 (or the only process): reports progress and writes the outputs.
    bool root() const { return rank_ == 0; }

    /// This process's renderer. `gpus` empty: `options.kind` alone (one device per rank in an MPI
    /// job, the rank's local index modulo the devices); "all" or N: that many devices (one process:
    /// all of them through MultiDeviceBackend; MPI: the local ranks share the first N). On rank 0 of
    /// a job of several ranks the backend drives the whole job; on the others, pass it to serve().
    Status make_backend(const SceneView& scene, const RenderSettings& settings, const BackendOptions& options,
                        const std::string& gpus, std::unique_ptr<RenderBackend>& out);

    /// Ranks other than 0: render the batches rank 0 hands out and join its reductions until it
    /// says stop; the exit status. Ends the job (MPI_Abort) on an error.
    int serve(RenderBackend& local);

    /// "rank 2: " in a job of several ranks, else "" (for messages).
    std::string message_prefix() const;
    /// In a job of several ranks, ends every rank with `code` (MPI_Abort) so none waits forever for
    /// this one; returns when this process runs alone.
    void abort_if_distributed(int code) const;

  private:
    int rank_ = 0;
    int size_ = 1;
};

/// The group of this process, once main has made it (null before): for fail().
RenderGroup* current_render_group();

} // namespace kiln::app
