#pragma once
/// \file
/// Accumulation of pixel samples into float sums, shared by every backend so the CPU and the GPU add
/// the same values in the same order.

#include "format/platform.h"
#include "runtime/core/adaptive.h"
#include "runtime/core/integrator.h"

#include <cstddef>
#include <cstdint>

namespace kiln {

/// Sums of one image: radiance (3 floats per pixel) and the optional first-hit channels (null when
/// disabled). Rows top to bottom.
struct FilmView {
    float* radiance = nullptr;    ///< RGB
    float* albedo = nullptr;      ///< RGB
    float* normal = nullptr;      ///< XYZ
    float* depth = nullptr;       ///< 1 per pixel
    float* material_id = nullptr; ///< 1 per pixel, the value of sample 0 (never summed)
    float* metal_rough = nullptr; ///< 2 per pixel
    float* bvh_heat = nullptr;    ///< 1 per pixel
    /// Adaptive sampling (runtime/core/adaptive.h), null otherwise: the RGB sum of the samples of
    /// odd index (the second half-buffer), and each pixel's stop word; a stopped pixel takes none.
    float* radiance_odd = nullptr;
    const uint32_t* stopped_at = nullptr;
    /// Adaptive sampling, null otherwise: the cost units (path.h path_cost_units) of every sample
    /// added, a pixel's cost per sample for the mean goal's allocation (runtime/app/adaptive.h);
    /// integers, so the sum is exact and the same in any order.
    uint32_t* cost_sum = nullptr;
};

/// Adds sample `sample_index` of pixel `p`. Callers add a pixel's samples in index order.
KILN_HD KILN_INLINE void film_add(const FilmView& film, size_t p, const PixelSample& r,
                                  uint32_t sample_index) {
    // Backends skip stopped pixels before tracing; this keeps every pipeline right if one does not.
    if (!pixel_sampling(film.stopped_at, p)) return;
    film.radiance[3 * p] += r.radiance.x;
    film.radiance[3 * p + 1] += r.radiance.y;
    film.radiance[3 * p + 2] += r.radiance.z;
    if (film.radiance_odd != nullptr && (sample_index & 1u) != 0u) {
        film.radiance_odd[3 * p] += r.radiance.x;
        film.radiance_odd[3 * p + 1] += r.radiance.y;
        film.radiance_odd[3 * p + 2] += r.radiance.z;
    }
    if (film.cost_sum != nullptr)
        film.cost_sum[p] = saturating_add(film.cost_sum[p], path_cost_units(r.path_depth, r.path_flags));
    if (film.albedo != nullptr) {
        film.albedo[3 * p] += r.albedo.x;
        film.albedo[3 * p + 1] += r.albedo.y;
        film.albedo[3 * p + 2] += r.albedo.z;
    }
    if (film.normal != nullptr) {
        film.normal[3 * p] += r.normal.x;
        film.normal[3 * p + 1] += r.normal.y;
        film.normal[3 * p + 2] += r.normal.z;
    }
    if (film.depth != nullptr) film.depth[p] += r.depth;
    if (film.material_id != nullptr && sample_index == 0) film.material_id[p] = r.material_id;
    if (film.metal_rough != nullptr) {
        film.metal_rough[2 * p] += r.metallic;
        film.metal_rough[2 * p + 1] += r.roughness;
    }
    if (film.bvh_heat != nullptr) film.bvh_heat[p] += r.bvh_nodes;
}

} // namespace kiln
