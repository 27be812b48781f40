// kiln-render-mpi's RenderGroup: the ranks of an MPI job (docs/multi-gpu.md). Rank 0 drives the
// render through mpi::RootBackend; the others serve() its batches.
#include "runtime/app/mpi_backend.h"
#include "runtime/app/mpi_protocol.h"
#include "runtime/app/multi_device.h"
#include "runtime/app/render_group.h"
#include "runtime/cuda/cuda_renderer.h"

#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

namespace kiln::app {

namespace {

RenderGroup* g_group = nullptr;

/// What every rank must agree on for the sums to add up: image, integrator settings, AOVs, scene.
std::string render_key(const SceneView& scene, const RenderSettings& s, const BackendOptions& o) {
    return std::to_string(s.width) + "x" + std::to_string(s.height) + " depth " + std::to_string(s.max_depth) +
           " seed " + std::to_string(s.seed) + " rr " + std::to_string(s.rr_start_depth) + " integrator " +
           std::to_string(s.integrator) + " env " + std::to_string(s.environment) + " aovs " +
           std::to_string(o.aov_mask) + " scene " + std::to_string(scene.triangle_count) + "/" +
           std::to_string(scene.analytic_count) + "/" + std::to_string(scene.node_count) + "/" +
           std::to_string(scene.material_count) + "/" + std::to_string(scene.light_count);
}

/// Every rank compares its key with rank 0's; any difference fails the job on every rank.
Status check_same_render(const std::string& key, int rank) {
    std::string root_key = key;
    int length = static_cast<int>(key.size());
    KILN_TRY(mpi::check(MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Bcast"));
    root_key.resize(static_cast<size_t>(length));
    KILN_TRY(mpi::check(MPI_Bcast(root_key.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD), "MPI_Bcast"));
    int differs = root_key != key ? 1 : 0;
    if (differs) {
        std::fprintf(stderr, "kiln-render: rank %d renders '%s', rank 0 renders '%s'\n", rank, key.c_str(),
                     root_key.c_str());
    }
    int any = 0;
    KILN_TRY(mpi::check(MPI_Allreduce(&differs, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD), "MPI_Allreduce"));
    if (any) return Status::error("the ranks disagree on the scene or the render settings (see above)");
    return Status::success();
}

[[noreturn]] void abort_job(int rank, const std::string& message, int code) {
    std::fprintf(stderr, "kiln-render: rank %d: %s\n", rank, message.c_str());
    MPI_Abort(MPI_COMM_WORLD, code);
    std::exit(code);
}

} // namespace

RenderGroup* current_render_group() { return g_group; }

RenderGroup::RenderGroup(int& argc, char**& argv) {
    int provided = 0;
    if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        std::fprintf(stderr, "kiln-render: MPI_Init_thread failed\n");
        std::exit(1);
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    if (provided < MPI_THREAD_FUNNELED && size_ > 1) {
        abort_job(rank_, "this MPI does not support MPI_THREAD_FUNNELED (rank 0 renders on a thread)", 1);
    }
    g_group = this;
}

RenderGroup::~RenderGroup() {
    g_group = nullptr;
    MPI_Finalize();
}

std::string RenderGroup::message_prefix() const {
    return size_ > 1 ? "rank " + std::to_string(rank_) + ": " : std::string();
}

void RenderGroup::abort_if_distributed(int code) const {
    if (size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
}

Status RenderGroup::make_backend(const SceneView& scene, const RenderSettings& settings,
                                 const BackendOptions& options, const std::string& gpus,
                                 std::unique_ptr<RenderBackend>& out) {
    if (size_ == 1) {
        if (gpus.empty()) return app::make_backend(scene, settings, options, out);
        return make_multi_device_backend(scene, settings, options, gpus, out);
    }
    // The ranks of this machine: they share its GPUs and its cores.
    MPI_Comm local_comm = MPI_COMM_NULL;
    KILN_TRY(mpi::check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local_comm),
                        "MPI_Comm_split_type"));
    int local_rank = 0, local_size = 1;
    MPI_Comm_rank(local_comm, &local_rank);
    MPI_Comm_size(local_comm, &local_size);
    MPI_Comm_free(&local_comm);

    BackendOptions o = options;
    o.verbose = options.verbose && root();
    std::string why;
    const int devices = o.kind == "cpu" ? 0 : cuda::device_count(&why);
    if (!gpus.empty() && o.kind == "cpu") return Status::error("--gpus needs the CUDA backend (not --backend cpu)");
    if (o.kind == "cuda" && devices == 0) return Status::error("--backend cuda: " + why + "; render on the CPU with --backend cpu");
    if (!gpus.empty() && devices == 0) return Status::error("--gpus " + gpus + ": no usable CUDA device (" + why + ")");
    if (devices > 0) {
        uint32_t usable = static_cast<uint32_t>(devices);
        if (!gpus.empty()) KILN_TRY(parse_gpu_count(gpus, devices, usable));
        o.kind = "cuda";
        o.device = local_rank % static_cast<int>(usable);
        if (local_rank == 0 && static_cast<uint32_t>(local_size) > usable) {
            std::fprintf(stderr, "kiln-render: %srank %d: %d ranks on this machine share %u GPUs\n",
                         "warning: ", rank_, local_size, usable);
        }
    } else {
        o.kind = "cpu";
        if (o.threads == 0) {
            o.threads = std::max(1u, std::thread::hardware_concurrency() / static_cast<uint32_t>(local_size));
        }
    }
    std::unique_ptr<RenderBackend> local;
    KILN_TRY(app::make_backend(scene, settings, o, local));
    KILN_TRY(check_same_render(render_key(scene, settings, o), rank_));
    if (root()) {
        if (options.verbose) {
            std::fprintf(stderr, "kiln-render: %d MPI ranks, rank 0 on %s\n", size_, local->name());
        }
        out = std::make_unique<mpi::RootBackend>(std::move(local), size_);
    } else {
        out = std::move(local);
    }
    return Status::success();
}

int RenderGroup::serve(RenderBackend& local) {
    // Test hook (tests/cli/mpi_render.sh): this rank fails its first batch, as a device fault would.
    const char* fail_rank = std::getenv("KILN_MPI_FAIL_RANK");
    const bool inject_failure = fail_rank != nullptr && std::atoi(fail_rank) == rank_;
    for (;;) {
        const mpi::Counters c{local.samples_traced(), local.rays_traced(), local.nonfinite_samples()};
        if (Status s = mpi::check(MPI_Send(&c, 3, MPI_UINT64_T, 0, mpi::kTagRequest, MPI_COMM_WORLD), "MPI_Send");
            !s.ok()) {
            abort_job(rank_, s.message(), 1);
        }
        for (bool waiting = true; waiting;) {
            MPI_Status st;
            uint32_t msg[2] = {0, 0};
            Status s = mpi::wait_message(0, MPI_ANY_TAG, st);
            if (s.ok()) {
                s = mpi::check(MPI_Recv(msg, 2, MPI_UINT32_T, 0, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
                               "MPI_Recv");
            }
            if (!s.ok()) abort_job(rank_, s.message(), 1);
            switch (st.MPI_TAG) {
            case mpi::kTagBatch:
                s = inject_failure ? Status::error("injected failure (KILN_MPI_FAIL_RANK)")
                                   : local.render_range(msg[0], msg[1]);
                if (!s.ok()) {
                    abort_job(rank_, "samples [" + std::to_string(msg[0]) + ", " + std::to_string(msg[1]) +
                                         "): " + s.message(),
                              1);
                }
                waiting = false;
                break;
            case mpi::kTagReduce: {
                std::vector<std::vector<double>> none;
                s = mpi::reduce_sums(local, false, none);
                if (!s.ok()) abort_job(rank_, s.message(), 1);
                break;
            }
            case mpi::kTagStop:
                return 0;
            default:
                abort_job(rank_, "unexpected message tag " + std::to_string(st.MPI_TAG) + " from rank 0", 1);
            }
        }
    }
}

} // namespace kiln::app
