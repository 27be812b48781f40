#include "bench/bvh/rays.h"

#include "runtime/core/math.h"
#include "runtime/core/scene_query.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include <time.h>

namespace kiln::bench {
namespace {

TraceClock g_clock = TraceClock::Wall;

/// CPU seconds the calling thread has run.
double thread_cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Vec3 v3(const float p[3]) { return Vec3{p[0], p[1], p[2]}; }
Vec3 sub3(Vec3 a, Vec3 b) { return Vec3{a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 add3(Vec3 a, Vec3 b) { return Vec3{a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 mul3(Vec3 a, float s) { return Vec3{a.x * s, a.y * s, a.z * s}; }
float dot3(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross3(Vec3 a, Vec3 b) { return Vec3{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
Vec3 unit3(Vec3 a) {
    const float l = std::sqrt(dot3(a, a));
    return l > 0.0f ? mul3(a, 1.0f / l) : Vec3{0.0f, 0.0f, 1.0f};
}

/// PCG-style 32-bit hash to [0, 1).
float hash01(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return static_cast<float>(x >> 8) * (1.0f / 16777216.0f);
}

/// Runs body(begin, end) over [0, n) in chunks on `threads` threads; returns wall seconds, or with
/// TraceClock::ThreadCpu the workers' CPU seconds divided by `threads`.
template <typename F>
double parallel_for(size_t n, uint32_t threads, F&& body) {
    constexpr size_t kChunk = 1024;
    std::atomic<size_t> next{0};
    std::vector<double> cpu_seconds(threads, 0.0);
    auto worker = [&](uint32_t id) {
        const double start = thread_cpu_seconds();
        for (;;) {
            const size_t b = next.fetch_add(kChunk);
            if (b >= n) break;
            body(b, std::min(n, b + kChunk));
        }
        cpu_seconds[id] = thread_cpu_seconds() - start;
    };
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> pool;
    for (uint32_t i = 1; i < threads; ++i) pool.emplace_back(worker, i);
    worker(0);
    for (std::thread& t : pool) t.join();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (g_clock == TraceClock::Wall) return wall;
    double cpu = 0.0;
    for (const double c : cpu_seconds) cpu += c;
    return cpu / static_cast<double>(threads);
}

} // namespace

void set_trace_clock(TraceClock clock) { g_clock = clock; }

std::vector<Ray> make_primary_rays(const BenchCamera& camera, uint32_t width, uint32_t height) {
    const Vec3 eye = v3(camera.eye);
    const Vec3 forward = unit3(sub3(v3(camera.lookat), eye));
    const Vec3 right = unit3(cross3(forward, v3(camera.up)));
    const Vec3 up = cross3(right, forward);
    const float tan_half = std::tan(camera.fovy_degrees * 3.14159265f / 180.0f);
    const float aspect = static_cast<float>(width) / static_cast<float>(height);
    std::vector<Ray> rays;
    rays.reserve(static_cast<size_t>(width) * height);
    for (uint32_t y = 0; y < height; ++y) {
        for (uint32_t x = 0; x < width; ++x) {
            const float sx = (2.0f * (static_cast<float>(x) + 0.5f) / static_cast<float>(width) - 1.0f) * tan_half * aspect;
            const float sy = (1.0f - 2.0f * (static_cast<float>(y) + 0.5f) / static_cast<float>(height)) * tan_half;
            Ray r;
            r.origin = eye;
            r.direction = unit3(add3(forward, add3(mul3(right, sx), mul3(up, sy))));
            rays.push_back(r);
        }
    }
    return rays;
}

std::vector<Ray> make_diffuse_rays(std::span<const Ray> primary, std::span<const BenchHit> hits,
                                   std::span<const format::TrianglePositions> triangles) {
    std::vector<Ray> rays;
    rays.reserve(primary.size());
    for (size_t i = 0; i < primary.size(); ++i) {
        if (hits[i].triangle == format::kNone) continue;
        const format::TrianglePositions& tri = triangles[hits[i].triangle];
        Vec3 n = unit3(cross3(sub3(v3(tri.p1), v3(tri.p0)), sub3(v3(tri.p2), v3(tri.p0))));
        if (dot3(n, primary[i].direction) > 0.0f) n = mul3(n, -1.0f);
        const Vec3 p = add3(primary[i].origin, mul3(primary[i].direction, hits[i].t));
        // Cosine-weighted direction about n (Malley's method).
        const float u1 = hash01(static_cast<uint32_t>(2 * i + 1)), u2 = hash01(static_cast<uint32_t>(2 * i + 2) * 0x9e3779b9u);
        const float r = std::sqrt(u1), phi = 6.28318531f * u2;
        const Vec3 a = std::fabs(n.x) > 0.9f ? Vec3{0.0f, 1.0f, 0.0f} : Vec3{1.0f, 0.0f, 0.0f};
        const Vec3 tx = unit3(cross3(a, n)), ty = cross3(n, tx);
        const Vec3 d = add3(add3(mul3(tx, r * std::cos(phi)), mul3(ty, r * std::sin(phi))),
                            mul3(n, std::sqrt(std::max(0.0f, 1.0f - u1))));
        Ray out;
        out.origin = offset_ray_origin(p, n);
        out.direction = unit3(d);
        rays.push_back(out);
    }
    return rays;
}

double trace_kiln(const SceneView& scene, std::span<const uint32_t> leaf_to_input, std::span<const Ray> rays,
                  uint32_t threads, std::vector<BenchHit>& hits) {
    hits.assign(rays.size(), BenchHit{kInfinity, format::kNone});
    return parallel_for(rays.size(), threads, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) {
            Hit h;
            if (scene_intersect_closest(scene, rays[i], h)) hits[i] = BenchHit{h.t, leaf_to_input[h.primitive]};
        }
    });
}

double trace_embree(RTCScene scene, std::span<const Ray> rays, uint32_t threads, std::vector<BenchHit>& hits) {
    hits.assign(rays.size(), BenchHit{kInfinity, format::kNone});
    return parallel_for(rays.size(), threads, [&](size_t b, size_t e) {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        for (size_t i = b; i < e; ++i) {
            const Ray& r = rays[i];
            RTCRayHit rh;
            rh.ray.org_x = r.origin.x;
            rh.ray.org_y = r.origin.y;
            rh.ray.org_z = r.origin.z;
            rh.ray.tnear = 0.0f;
            rh.ray.dir_x = r.direction.x;
            rh.ray.dir_y = r.direction.y;
            rh.ray.dir_z = r.direction.z;
            rh.ray.time = 0.0f;
            rh.ray.tfar = r.t_max;
            rh.ray.mask = 0xffffffffu;
            rh.ray.id = 0;
            rh.ray.flags = 0;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(scene, &context, &rh);
            if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) hits[i] = BenchHit{rh.ray.tfar, rh.hit.primID};
        }
    });
}

HitAgreement compare_hits(std::span<const BenchHit> a, std::span<const BenchHit> b, float relative_t) {
    HitAgreement g;
    g.rays = a.size();
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
        const bool ha = a[i].triangle != format::kNone, hb = b[i].triangle != format::kNone;
        if (!ha && !hb) {
            ++g.both_miss;
        } else if (ha != hb) {
            ++g.mismatches;
        } else if (std::fabs(a[i].t - b[i].t) > relative_t * std::max(a[i].t, b[i].t)) {
            ++g.mismatches;
        } else if (a[i].triangle == b[i].triangle) {
            ++g.same;
        } else {
            ++g.ties;
        }
    }
    return g;
}

} // namespace kiln::bench
