#pragma once
/// \file
/// Rank 0's RenderBackend in kiln-render-mpi: renders a pass by handing out sample batches, from one
/// counter, to the other ranks as they ask and to its own renderer (on a thread of its own, so the
/// main thread keeps answering); reduces the ranks' sums when the image or a checkpoint is needed.

#include "format/status.h"
#include "runtime/app/backend.h"
#include "runtime/app/mpi_protocol.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace kiln::app::mpi {

class RootBackend final : public RenderBackend {
  public:
    /// `local`: rank 0's own renderer; `ranks`: the size of MPI_COMM_WORLD.
    RootBackend(std::unique_ptr<RenderBackend> local, int ranks, uint32_t batches_per_rank = 8);
    /// Tells every worker to stop.
    ~RootBackend() override;

    const char* name() const override { return local_->name(); }
    Status render_samples(uint32_t end) override;
    Status render_range(uint32_t, uint32_t) override {
        return Status::error("MPI rank 0: render_range is not supported");
    }
    uint32_t samples_done() const override { return samples_done_; }
    uint64_t samples_traced() const override;
    uint64_t rays_traced() const override;
    uint64_t nonfinite_samples() const override;
    uint32_t thread_count() const override { return local_->thread_count(); }
    Status mean_radiance(std::vector<float>& out) const override;
    Status mean_aov(host::Aov aov, std::vector<float>& out) const override;
    Status save_state(AccumulationState& out) const override;
    Status load_state(const AccumulationState& in) override;
    void fill_stats(RenderStats& s) const override { local_->fill_stats(s); }

  private:
    Status start_workers();
    Status send(int rank, Tag tag, uint32_t a, uint32_t b) const;
    /// Every rank's sums added, and the loaded checkpoint's; cached until the next pass.
    Status reduce() const;
    Counters totals() const;

    std::unique_ptr<RenderBackend> local_;
    int ranks_ = 1;
    uint32_t batches_per_rank_ = 8;
    uint32_t samples_done_ = 0;
    bool started_ = false;
    std::vector<int> idle_;          ///< workers whose request is pending
    std::vector<Counters> counters_; ///< per rank, from its latest request
    std::vector<uint64_t> batches_;  ///< batches rendered per rank
    bool have_base_ = false;
    AccumulationState base_;         ///< a loaded checkpoint
    mutable bool reduced_valid_ = false;
    mutable AccumulationState reduced_;
};

} // namespace kiln::app::mpi
