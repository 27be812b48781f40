#pragma once
/// \file
/// Ray sets of bench/trace (docs/bench.md, "Trace-only benchmark"): camera rays, one-bounce diffuse
/// rays, shadow rays and rays from a file; the CPU traversals that trace them, the reference
/// (runtime/core/traverse.h) among them as the oracle; and the comparison of two hit lists.

#include "format/status.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/trace_bvh.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::bench {

/// A ray set: rays of one kind and the query that traces them.
struct RaySet {
    std::string kind; ///< "primary", "diffuse", "shadow" or "file"
    bool any_hit = false;
    std::vector<Ray> rays;
};

/// Camera rays of the scene's camera at width x height: `spp` jittered samples per pixel (lens
/// sampled too), or with `grid` > 0 a regular grid x grid of sub-pixel positions through the lens
/// centre (the layout of tinybvh's speed test). Deterministic.
RaySet make_camera_rays(const SceneView& scene, uint32_t width, uint32_t height, uint32_t spp, uint32_t grid);

/// The camera rays of tinybvh's speed test (tiny_bvh_speedtest.cpp, 1.6.7), so a peer and Kiln
/// trace the same rays: 480x320 pixels x a 4x4 grid, in 4x4-pixel tiles (ray index ((ty * 120 +
/// tx) * 16 + y * 4 + x) * 16 + s), world up +y, view = normalize(target - eye), right =
/// normalize(cross(up, view)), up' = 0.8 cross(view, right), the image plane at eye + 2 view
/// spanning [-right, right] x [up', -up'], u = (4 px + s % 4) / 1920, v = (4 py + s / 4) / 1280.
RaySet make_peer_camera_rays(Vec3 eye, Vec3 target);

/// One cosine-distributed ray about the geometric normal (on the incoming side) of each hit of
/// `primary`; misses give none. Deterministic (hashed per ray index).
RaySet make_diffuse_rays(const SceneView& scene, std::span<const Ray> primary, std::span<const TraceHit> hits);

/// From each hit of `primary`, a shadow ray (any hit) to a point on a light picked by the scene's
/// light table (uniformly when it has none), built as next-event estimation builds it: both ends
/// moved off their surfaces, t in (0, 1). Empty when the scene has no lights.
RaySet make_shadow_rays(const SceneView& scene, std::span<const Ray> primary, std::span<const TraceHit> hits);

/// Rays from a binary file: per ray float32 origin xyz, direction xyz, tmin, tmax (32 bytes,
/// little-endian). Kiln's queries are over (0, tmax): a tmin other than 0 is refused.
Status read_ray_file(const std::string& path, RaySet& out);
Status write_ray_file(const std::string& path, std::span<const Ray> rays);

/// Which CPU traversal traces a set.
enum class CpuLayout { Reference, Trace, Wide };

/// Traces every ray on `threads` threads; closest hits go to `hits`, any-hit results to `occluded`.
/// Returns wall seconds.
double trace_cpu(const SceneView& scene, CpuLayout layout, const RaySet& set, uint32_t threads,
                 std::vector<TraceHit>& hits, std::vector<uint32_t>& occluded);

/// How two hit lists agree. Closest hits: the same primitive with t within `relative_t`, or a
/// different primitive at a t within it (a tie: shared edges, coincident surfaces); otherwise a
/// mismatch (one misses, or t differs). The t difference is taken relative to t + |o| / |d| (max
/// norms of the ray's origin and direction): a hit point carries the rounding of its coordinates,
/// so a short hit far from the world's origin (a ray leaving one wall for the next, at a corner)
/// differs by a few ulps of those coordinates, not of t. Any-hit: equal flags or a mismatch.
struct HitAgreement {
    uint64_t rays = 0;
    uint64_t hits = 0;       ///< rays the oracle finds a hit for
    uint64_t same = 0;
    uint64_t ties = 0;
    uint64_t mismatches = 0;
    double max_relative_t = 0.0; ///< largest relative t difference (above) among agreeing hits
};
/// `disagreeing`, where given, receives the indices of the mismatching rays.
HitAgreement compare_closest(std::span<const Ray> rays, std::span<const TraceHit> oracle, std::span<const TraceHit> got,
                             float relative_t, std::vector<size_t>* disagreeing = nullptr);
HitAgreement compare_any(std::span<const uint32_t> oracle, std::span<const uint32_t> got,
                         std::vector<size_t>* disagreeing = nullptr);
/// One line per listed ray (at most `max`): its origin, direction and t_max, and both sides' hits
/// (primitive, instance, t) or occlusion, for a failing agreement test's message.
std::string describe_rays(const RaySet& set, std::span<const size_t> which, std::span<const TraceHit> oracle,
                          std::span<const TraceHit> got, std::span<const uint32_t> oracle_occluded,
                          std::span<const uint32_t> got_occluded, size_t max);

} // namespace kiln::bench
