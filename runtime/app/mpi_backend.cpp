#include "runtime/app/mpi_backend.h"

#include "runtime/app/accumulation.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>

namespace kiln::app::mpi {

RootBackend::RootBackend(std::unique_ptr<RenderBackend> local, int ranks, uint32_t batches_per_rank)
    : local_(std::move(local)), ranks_(ranks), batches_per_rank_(std::max(1u, batches_per_rank)),
      counters_(static_cast<size_t>(ranks)), batches_(static_cast<size_t>(ranks), 0) {}

RootBackend::~RootBackend() {
    // A failed start or send ends the job through the caller's MPI_Abort; nothing to add here.
    if (!start_workers().ok()) return;
    for (int r : idle_) (void)send(r, kTagStop, 0, 0);
    if (std::getenv("KILN_MPI_VERBOSE") != nullptr) {
        std::string line = "kiln-render: batches per rank:";
        for (uint64_t b : batches_) {
            line += ' ';
            line += std::to_string(b);
        }
        std::fprintf(stderr, "%s\n", line.c_str());
    }
}

Status RootBackend::send(int rank, Tag tag, uint32_t a, uint32_t b) const {
    const uint32_t msg[2] = {a, b};
    return check(MPI_Send(msg, 2, MPI_UINT32_T, rank, tag, MPI_COMM_WORLD), "MPI_Send");
}

Status RootBackend::start_workers() {
    if (started_) return Status::success();
    started_ = true;
    for (int r = 1; r < ranks_; ++r) {
        MPI_Status st;
        KILN_TRY(wait_message(r, kTagRequest, st));
        Counters c;
        KILN_TRY(check(MPI_Recv(&c, 3, MPI_UINT64_T, r, kTagRequest, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv"));
        counters_[static_cast<size_t>(r)] = c;
        idle_.push_back(r);
    }
    return Status::success();
}

Status RootBackend::render_samples(uint32_t end) {
    if (end < samples_done_) return Status::error("MPI render: samples already rendered");
    if (end == samples_done_) return Status::success();
    KILN_TRY(start_workers());
    const uint64_t count = end - samples_done_;
    const uint64_t pieces = uint64_t{batches_per_rank_} * static_cast<uint64_t>(ranks_);
    const uint32_t batch = static_cast<uint32_t>(std::max<uint64_t>(1, (count + pieces - 1) / pieces));
    std::mutex mutex;
    uint32_t next = samples_done_;
    // Batches leave in increasing order, so every rank adds its samples in index order.
    auto take = [&](uint32_t& s0, uint32_t& s1) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (next >= end) return false;
        s0 = next;
        s1 = static_cast<uint32_t>(std::min<uint64_t>(end, uint64_t{next} + batch));
        next = s1;
        return true;
    };
    Status local_status = Status::success();
    std::thread local([&] {
        uint32_t s0 = 0, s1 = 0;
        while (take(s0, s1)) {
            if (Status s = local_->render_range(s0, s1); !s.ok()) {
                local_status = s;
                const std::lock_guard<std::mutex> lock(mutex);
                next = end; // hand out nothing more: the pass fails
                return;
            }
            ++batches_[0];
        }
    });
    Status status = Status::success();
    int outstanding = 0;
    std::vector<int> still_idle;
    for (int r : idle_) {
        uint32_t s0 = 0, s1 = 0;
        if (take(s0, s1)) {
            status = send(r, kTagBatch, s0, s1);
            if (!status.ok()) break;
            ++outstanding;
        } else {
            still_idle.push_back(r);
        }
    }
    idle_.swap(still_idle);
    const auto stop_handing_out = [&] {
        const std::lock_guard<std::mutex> lock(mutex);
        next = end;
    };
    while (status.ok() && outstanding > 0) {
        MPI_Status st;
        status = wait_message(MPI_ANY_SOURCE, kTagRequest, st);
        if (!status.ok()) break;
        const int r = st.MPI_SOURCE;
        Counters c;
        status = check(MPI_Recv(&c, 3, MPI_UINT64_T, r, kTagRequest, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
        if (!status.ok()) break;
        counters_[static_cast<size_t>(r)] = c;
        ++batches_[static_cast<size_t>(r)];
        --outstanding;
        uint32_t s0 = 0, s1 = 0;
        if (take(s0, s1)) {
            status = send(r, kTagBatch, s0, s1);
            ++outstanding;
        } else {
            idle_.push_back(r);
        }
    }
    if (!status.ok()) stop_handing_out();
    local.join();
    KILN_TRY(status);
    if (!local_status.ok()) return Status::error("rank 0: " + local_status.message());
    samples_done_ = end;
    reduced_valid_ = false;
    return Status::success();
}

Counters RootBackend::totals() const {
    Counters t;
    if (have_base_) t = {base_.samples, base_.rays, base_.nonfinite};
    t.samples += local_->samples_traced();
    t.rays += local_->rays_traced();
    t.nonfinite += local_->nonfinite_samples();
    for (size_t r = 1; r < counters_.size(); ++r) {
        t.samples += counters_[r].samples;
        t.rays += counters_[r].rays;
        t.nonfinite += counters_[r].nonfinite;
    }
    return t;
}

uint64_t RootBackend::samples_traced() const { return totals().samples; }
uint64_t RootBackend::rays_traced() const { return totals().rays; }
uint64_t RootBackend::nonfinite_samples() const { return totals().nonfinite; }

Status RootBackend::reduce() const {
    if (reduced_valid_) return Status::success();
    // Every worker is pending outside a pass; RootBackend's own state is logically unchanged.
    auto* self = const_cast<RootBackend*>(this);
    KILN_TRY(self->start_workers());
    for (int r : idle_) KILN_TRY(send(r, kTagReduce, 0, 0));
    std::vector<std::vector<double>> sums;
    KILN_TRY(reduce_sums(*local_, true, sums));
    const auto finish = [&](std::vector<double>& sum, const std::vector<float>& base, bool by_max,
                            std::vector<float>& out) {
        if (have_base_ && base.size() == sum.size()) {
            for (size_t i = 0; i < sum.size(); ++i) {
                sum[i] = by_max ? std::max(sum[i], static_cast<double>(base[i])) : sum[i] + static_cast<double>(base[i]);
            }
        }
        out.resize(sum.size());
        for (size_t i = 0; i < sum.size(); ++i) out[i] = static_cast<float>(sum[i]);
    };
    finish(sums[0], base_.radiance, false, reduced_.radiance);
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        finish(sums[1 + i], base_.aovs[i], static_cast<host::Aov>(i) == host::Aov::MaterialId, reduced_.aovs[i]);
    }
    const Counters t = totals();
    reduced_.samples_done = samples_done_;
    reduced_.samples = t.samples;
    reduced_.rays = t.rays;
    reduced_.nonfinite = t.nonfinite;
    reduced_valid_ = true;
    return Status::success();
}

Status RootBackend::mean_radiance(std::vector<float>& out) const {
    KILN_TRY(reduce());
    state_mean_radiance(reduced_, out);
    return Status::success();
}

Status RootBackend::mean_aov(host::Aov aov, std::vector<float>& out) const {
    KILN_TRY(reduce());
    state_mean_aov(reduced_, aov, out);
    return Status::success();
}

Status RootBackend::save_state(AccumulationState& out) const {
    KILN_TRY(reduce());
    out = reduced_;
    return Status::success();
}

Status RootBackend::load_state(const AccumulationState& in) {
    if (samples_done_ != 0 || have_base_) return Status::error("MPI render: load_state after rendering");
    AccumulationState shape;
    KILN_TRY(local_->save_state(shape));
    if (in.radiance.size() != shape.radiance.size()) {
        return Status::error("MPI render: the saved radiance has " + std::to_string(in.radiance.size()) +
                             " floats, this image needs " + std::to_string(shape.radiance.size()));
    }
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if (in.aovs[i].size() != shape.aovs[i].size()) {
            return Status::error(std::string("MPI render: the saved AOV ") + host::kAovDescs[i].name +
                                 " does not match this render's");
        }
    }
    base_ = in;
    have_base_ = true;
    samples_done_ = in.samples_done;
    reduced_valid_ = false;
    return Status::success();
}

} // namespace kiln::app::mpi
