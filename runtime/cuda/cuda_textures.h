#pragma once
/// \file
/// Device copies of a scene's textures. Hardware mode: one CUDA mipmapped array (uchar4, each
/// compiled level copied as it is) and one texture object per texture, with the texture's wrap
/// modes, trilinear filtering and hardware sRGB decoding for colour textures; the device samples
/// them through runtime/core/texture.h's tex2DLod path. Software mode: the TexturePixels bytes are
/// copied and sampled by the same code the CPU runs (exact CPU/GPU agreement, for tests).

#include "format/status.h"
#include "runtime/core/scene_view.h"

#include <cstdint>
#include <vector>

namespace kiln::cuda {

class DeviceTextures {
  public:
    DeviceTextures() = default;
    ~DeviceTextures();
    DeviceTextures(const DeviceTextures&) = delete;
    DeviceTextures& operator=(const DeviceTextures&) = delete;

    /// Creates the device textures of `host` (host memory: a file mapping). Sets `out` to the
    /// device TextureSet. `bytes` receives the device memory used.
    Status create(const TextureSet& host, bool hardware, TextureSet& out, uint64_t& bytes);

  private:
    std::vector<void*> arrays_;            ///< cudaMipmappedArray_t
    std::vector<unsigned long long> objects_;
    void* device_infos_ = nullptr;
    void* device_pixels_ = nullptr;
    void* device_objects_ = nullptr;
};

} // namespace kiln::cuda
