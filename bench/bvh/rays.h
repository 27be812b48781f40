#pragma once
/// \file
/// Ray sets and multi-threaded tracing for bench/bvh: coherent primary rays from a pinhole camera,
/// incoherent diffuse rays from their hit points, traced by Kiln (runtime/core/traverse.h) and by
/// Embree (rtcIntersect1), and the check that both return the same hits.

#include "format/kiln_format.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

#include <embree3/rtcore.h>

#include <cstdint>
#include <span>
#include <vector>

namespace kiln::bench {

/// A pinhole camera (FOVY is the half angle, as in SceneSettings).
struct BenchCamera {
    float eye[3];
    float lookat[3];
    float up[3];
    float fovy_degrees;
};

/// One closest hit in input-triangle terms: t (kInfinity on a miss) and the input triangle index.
struct BenchHit {
    float t;
    uint32_t triangle; ///< format::kNone on a miss
};

/// width x height rays through pixel centres.
std::vector<Ray> make_primary_rays(const BenchCamera& camera, uint32_t width, uint32_t height);

/// One cosine-distributed ray off each hit of `primary` (misses give no ray), leaving the surface
/// on the side the primary ray came from, origin offset with offset_ray_origin. `triangles` is in
/// input order (BenchHit::triangle indexes it). Deterministic (hashed per ray index).
std::vector<Ray> make_diffuse_rays(std::span<const Ray> primary, std::span<const BenchHit> hits,
                                   std::span<const format::TrianglePositions> triangles);

/// What trace_kiln and trace_embree time. Wall: elapsed seconds. ThreadCpu: the CPU seconds of
/// the tracing threads divided by their count, which on a machine shared with other jobs counts
/// only the time the bench ran (the same as wall on an idle machine when the threads scale).
enum class TraceClock { Wall, ThreadCpu };
void set_trace_clock(TraceClock clock);

/// Traces `rays` with kiln::scene_intersect_closest (the reference traversal, or the CPU wide BVH
/// when `scene.host_traversal` is set) on `threads` threads; `leaf_to_input` maps the
/// leaf-order primitive of a hit to its input triangle. Returns seconds (set_trace_clock).
double trace_kiln(const SceneView& scene, std::span<const uint32_t> leaf_to_input, std::span<const Ray> rays,
                  uint32_t threads, std::vector<BenchHit>& hits);

/// Traces `rays` with rtcIntersect1 on `threads` threads. Returns seconds (set_trace_clock).
double trace_embree(RTCScene scene, std::span<const Ray> rays, uint32_t threads, std::vector<BenchHit>& hits);

/// How two hit lists agree.
struct HitAgreement {
    uint64_t rays = 0;
    uint64_t both_miss = 0;
    uint64_t same = 0;       ///< same triangle, t within the tolerance
    uint64_t ties = 0;       ///< different triangles at the same t (shared edges / vertices, duplicates)
    uint64_t mismatches = 0; ///< one misses, or t differs by more than the tolerance
};

/// Compares hit lists: t must agree within `relative_t` of the larger t.
HitAgreement compare_hits(std::span<const BenchHit> a, std::span<const BenchHit> b, float relative_t);

} // namespace kiln::bench
