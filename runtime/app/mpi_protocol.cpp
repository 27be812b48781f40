#include "runtime/app/mpi_protocol.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

namespace kiln::app::mpi {

Status check(int rc, const char* what) {
    if (rc == MPI_SUCCESS) return Status::success();
    char text[MPI_MAX_ERROR_STRING] = {};
    int length = 0;
    MPI_Error_string(rc, text, &length);
    return Status::error(std::string(what) + " failed: " + std::string(text, static_cast<size_t>(length)));
}

Status wait_message(int source, int tag, MPI_Status& status) {
    auto pause = std::chrono::microseconds(20);
    for (;;) {
        int flag = 0;
        KILN_TRY(check(MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe"));
        if (flag) return Status::success();
        std::this_thread::sleep_for(pause);
        pause = std::min(pause * 2, std::chrono::microseconds(1000));
    }
}

namespace {

/// Reduces one buffer in chunks (MPI counts are int; the double copy stays small).
Status reduce_buffer(const std::vector<float>& in, bool by_max, bool root, std::vector<double>& out) {
    constexpr size_t kChunk = size_t{1} << 20;
    if (root) out.assign(in.size(), 0.0);
    std::vector<double> send;
    std::vector<float> send_f, recv_f;
    for (size_t at = 0; at < in.size(); at += kChunk) {
        const size_t n = std::min(kChunk, in.size() - at);
        const int count = static_cast<int>(n);
        if (by_max) {
            // Material ids: one rank holds sample 0's value, the others the -1 they started from.
            send_f.assign(in.begin() + static_cast<ptrdiff_t>(at), in.begin() + static_cast<ptrdiff_t>(at + n));
            recv_f.assign(root ? n : 0, 0.0f);
            KILN_TRY(check(MPI_Reduce(send_f.data(), root ? recv_f.data() : nullptr, count, MPI_FLOAT, MPI_MAX, 0,
                                      MPI_COMM_WORLD),
                           "MPI_Reduce"));
            if (root) {
                for (size_t i = 0; i < n; ++i) out[at + i] = static_cast<double>(recv_f[i]);
            }
        } else {
            send.resize(n);
            for (size_t i = 0; i < n; ++i) send[i] = static_cast<double>(in[at + i]);
            KILN_TRY(check(MPI_Reduce(send.data(), root ? out.data() + at : nullptr, count, MPI_DOUBLE, MPI_SUM, 0,
                                      MPI_COMM_WORLD),
                           "MPI_Reduce"));
        }
    }
    return Status::success();
}

} // namespace

Status reduce_sums(const RenderBackend& local, bool root, std::vector<std::vector<double>>& out) {
    AccumulationState part;
    KILN_TRY(local.save_state(part));
    out.assign(1 + host::kAovCount, {});
    KILN_TRY(reduce_buffer(part.radiance, false, root, out[0]));
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        const bool by_max = static_cast<host::Aov>(i) == host::Aov::MaterialId;
        KILN_TRY(reduce_buffer(part.aovs[i], by_max, root, out[1 + i]));
    }
    if (!root) out.clear();
    return Status::success();
}

} // namespace kiln::app::mpi
