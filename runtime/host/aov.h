#pragma once
/// \file
/// The arbitrary output variables (AOVs) a backend can accumulate besides radiance: first-hit
/// debug channels of the camera ray, named as the EXR layers and PNG files that hold them.

#include <cstdint>
#include <string_view>

namespace kiln::host {

/// AOV kinds. The order is the order of layers in output files.
enum class Aov : uint32_t {
    Albedo = 0,     ///< material base color (emission for emitters), averaged over samples
    Normal = 1,     ///< world-space shading normal at the first hit, averaged over samples
    Depth = 2,      ///< distance to the first hit (0 on a miss), averaged over samples
    MaterialId = 3, ///< material index hit by sample 0 (-1 on a miss); never averaged
    MetalRough = 4, ///< metallic and roughness of the first hit, averaged over samples
    BvhHeat = 5,    ///< BVH nodes visited by the camera ray, averaged over samples
    /// Samples in each pixel (--target-noise stops pixels early; otherwise every pixel has the
    /// render's count). Kept by the backend's adaptive state, never accumulated by the film.
    Spp = 6,
};
inline constexpr uint32_t kAovCount = 7;

/// How an AOV is stored: its layer name and channel names ("albedo" + "R" -> "albedo.R").
struct AovDesc {
    const char* name;
    uint32_t channels;
    const char* channel_names[3];
};

inline constexpr AovDesc kAovDescs[kAovCount] = {
    {"albedo", 3, {"R", "G", "B"}},
    {"normal", 3, {"X", "Y", "Z"}},
    {"depth", 1, {"Z", nullptr, nullptr}},
    {"material_id", 1, {"id", nullptr, nullptr}},
    {"metal_rough", 2, {"metallic", "roughness", nullptr}},
    {"bvh_heat", 1, {"nodes", nullptr, nullptr}},
    {"spp", 1, {"count", nullptr, nullptr}},
};

/// The descriptor of one AOV.
inline const AovDesc& aov_desc(Aov aov) { return kAovDescs[static_cast<uint32_t>(aov)]; }

/// The bit of `aov` in an AOV mask.
constexpr uint32_t aov_bit(Aov aov) { return 1u << static_cast<uint32_t>(aov); }

/// Every AOV.
inline constexpr uint32_t kAllAovs = (1u << kAovCount) - 1u;

/// The AOV called `name`, or false when there is none.
inline bool aov_from_name(std::string_view name, Aov& out) {
    for (uint32_t i = 0; i < kAovCount; ++i) {
        if (name == kAovDescs[i].name) {
            out = static_cast<Aov>(i);
            return true;
        }
    }
    return false;
}

} // namespace kiln::host
