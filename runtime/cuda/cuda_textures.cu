#include "runtime/cuda/cuda_textures.h"

#include "runtime/cuda/cuda_check.h"

#include <cuda_runtime.h>

#include <string>

namespace kiln::cuda {

namespace {

cudaTextureAddressMode address_mode(uint32_t wrap) {
    switch (static_cast<format::TextureWrap>(wrap)) {
    case format::TextureWrap::MirroredRepeat: return cudaAddressModeMirror;
    case format::TextureWrap::ClampToEdge: return cudaAddressModeClamp;
    case format::TextureWrap::Repeat: break;
    }
    return cudaAddressModeWrap;
}

template <class T> Status copy_to_device(const T* host, size_t count, void*& device, uint64_t& bytes) {
    const size_t n = sizeof(T) * count;
    KILN_CUDA_TRY(cudaMalloc(&device, n == 0 ? 1 : n));
    if (n > 0) KILN_CUDA_TRY(cudaMemcpy(device, host, n, cudaMemcpyHostToDevice));
    bytes += n;
    return Status::success();
}

} // namespace

DeviceTextures::~DeviceTextures() {
    for (unsigned long long o : objects_) cudaDestroyTextureObject(static_cast<cudaTextureObject_t>(o));
    for (void* a : arrays_) cudaFreeMipmappedArray(static_cast<cudaMipmappedArray_t>(a));
    cudaFree(device_infos_);
    cudaFree(device_pixels_);
    cudaFree(device_objects_);
}

Status DeviceTextures::create(const TextureSet& host, bool hardware, TextureSet& out, uint64_t& bytes) {
    out = TextureSet{};
    bytes = 0;
    if (host.count == 0) return Status::success();
    KILN_TRY(copy_to_device(host.infos, host.count, device_infos_, bytes));
    out.infos = static_cast<const format::TextureInfo*>(device_infos_);
    out.count = host.count;
    if (!hardware) {
        KILN_TRY(copy_to_device(host.pixels, host.pixel_bytes, device_pixels_, bytes));
        out.pixels = static_cast<const uint8_t*>(device_pixels_);
        out.pixel_bytes = host.pixel_bytes;
        return Status::success();
    }
    const cudaChannelFormatDesc desc = cudaCreateChannelDesc<uchar4>();
    for (uint32_t i = 0; i < host.count; ++i) {
        const format::TextureInfo& info = host.infos[i];
        cudaMipmappedArray_t array = nullptr;
        KILN_CUDA_TRY(cudaMallocMipmappedArray(&array, &desc, make_cudaExtent(info.width, info.height, 0),
                                               info.mip_count));
        arrays_.push_back(array);
        for (uint32_t l = 0; l < info.mip_count; ++l) {
            cudaArray_t level = nullptr;
            KILN_CUDA_TRY(cudaGetMipmappedArrayLevel(&level, array, l));
            const size_t w = format::mip_extent(info.width, l), h = format::mip_extent(info.height, l);
            KILN_CUDA_TRY(cudaMemcpy2DToArray(level, 0, 0, host.pixels + info.mip_offsets[l], w * 4, w * 4, h,
                                              cudaMemcpyHostToDevice));
            bytes += w * h * 4;
        }
        cudaResourceDesc resource{};
        resource.resType = cudaResourceTypeMipmappedArray;
        resource.res.mipmap.mipmap = array;
        cudaTextureDesc tex{};
        tex.addressMode[0] = address_mode(info.wrap_s);
        tex.addressMode[1] = address_mode(info.wrap_t);
        tex.filterMode = cudaFilterModeLinear;
        tex.readMode = cudaReadModeNormalizedFloat;
        tex.normalizedCoords = 1;
        tex.sRGB = info.format == static_cast<uint32_t>(format::TextureFormat::Rgba8Srgb) ? 1 : 0;
        tex.mipmapFilterMode = cudaFilterModeLinear;
        tex.minMipmapLevelClamp = 0.0f;
        tex.maxMipmapLevelClamp = static_cast<float>(info.mip_count - 1);
        tex.maxAnisotropy = 1;
        cudaTextureObject_t object = 0;
        KILN_CUDA_TRY(cudaCreateTextureObject(&object, &resource, &tex, nullptr));
        objects_.push_back(object);
    }
    KILN_TRY(copy_to_device(objects_.data(), objects_.size(), device_objects_, bytes));
    out.objects = static_cast<const unsigned long long*>(device_objects_);
    return Status::success();
}

} // namespace kiln::cuda
