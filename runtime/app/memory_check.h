#pragma once
/// \file
/// Host memory checks before kiln-render allocates what the command line sizes (the film sums,
/// the output buffers, checkpoint copies): an image too large for this machine is refused up front
/// with the bytes needed and available (exit 1), instead of std::bad_alloc hours into a render.
/// The CUDA backend checks device memory itself (cudaMemGetInfo, runtime/cuda/cuda_renderer.cu).

#include "format/status.h"

#include <cstdint>
#include <string>

namespace kiln::app {

/// What a render of one size holds in host memory at its peak, in bytes.
struct HostMemoryNeed {
    uint64_t film = 0;       ///< the CPU backend's float sums (radiance and AOVs); 0 on the GPU
    uint64_t output = 0;     ///< means handed to the writer and the encoder's copies of them
    uint64_t checkpoint = 0; ///< copies of the sums: one to save a checkpoint, two to resume one
    uint64_t total() const { return film + output + checkpoint; }
};

/// What the render needs. `aov_floats`: floats per pixel of the enabled AOVs; `cpu_film`: the
/// sums live in host memory (the CPU backend); `exr`: the output is an EXR (planes are copied
/// per channel and compressed in memory) rather than PNGs; `state_copies`: copies of the sums
/// held besides the film (1 for --checkpoint: the saved state; 2 for --resume: the file read and
/// its parsed buffers).
HostMemoryNeed host_memory_need(uint32_t width, uint32_t height, uint32_t aov_floats, bool cpu_film,
                                bool exr, uint32_t state_copies);

/// Bytes this process can still allocate: MemAvailable of /proc/meminfo (sysinfo's free and
/// buffer memory when that is unreadable), lowered to what RLIMIT_AS / RLIMIT_DATA leave.
/// `source` says where the figure came from, for the message.
uint64_t available_host_memory(std::string& source);

/// Fails, with both figures in bytes and GiB, when `need` does not fit in `available` bytes.
/// `what` describes the render ("65536x65536 at 4 AOV floats per pixel").
Status check_host_memory(const HostMemoryNeed& need, uint64_t available, const std::string& source,
                         const std::string& what);

/// "12.3 GiB" style size.
std::string format_bytes(uint64_t bytes);

} // namespace kiln::app
