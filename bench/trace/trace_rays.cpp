#include "bench/trace/trace_rays.h"

#include "format/parallel.h"
#include "runtime/core/camera.h"
#include "runtime/core/light_sample.h"
#include "runtime/core/rng.h"
#include "runtime/core/sampling.h"
#include "runtime/core/surface.h"
#include "runtime/core/trace_bvh.h"
#include "runtime/core/traverse.h"
#include "runtime/core/traverse_wide.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace kiln::bench {
namespace {

/// Uniform numbers of ray `i`, dimension `d` (the renderer's hash, seeded apart from renders).
float uniform(uint64_t i, uint32_t d) {
    const RngKey key{0x7472u, static_cast<uint32_t>(i), static_cast<uint32_t>(i >> 32)};
    return rng_uniform(key, d);
}

Hit unpack(const TraceHit& h) {
    Hit hit;
    hit.t = h.t;
    hit.kind = static_cast<uint32_t>((h.primitive & kTraceHitAnalytic) != 0 ? HitKind::Analytic : HitKind::Triangle);
    hit.primitive = h.primitive & ~kTraceHitAnalytic;
    hit.u = h.u;
    hit.v = h.v;
    hit.instance = h.instance;
    return hit;
}

/// The hit point of `ray` and its geometric normal facing the ray's origin.
void hit_frame(const SceneView& scene, const Ray& ray, const TraceHit& h, Vec3& p, Vec3& n) {
    const SurfacePoint sp = surface_point(scene, ray, unpack(h));
    p = sp.position;
    n = dot(sp.geometric_normal, ray.direction) > 0.0f ? -sp.geometric_normal : sp.geometric_normal;
}

} // namespace

RaySet make_camera_rays(const SceneView& scene, uint32_t width, uint32_t height, uint32_t spp, uint32_t grid) {
    RaySet set;
    set.kind = "primary";
    const Camera camera = make_camera(*scene.settings, width, height);
    const uint32_t per_pixel = grid > 0 ? grid * grid : std::max(1u, spp);
    set.rays.resize(uint64_t{width} * height * per_pixel);
    // Sample-major order within a pixel row block: consecutive rays are neighbouring pixels, as a
    // renderer's wave of one sample per pixel launches them.
    for (uint32_t s = 0; s < per_pixel; ++s) {
        for (uint32_t y = 0; y < height; ++y) {
            for (uint32_t x = 0; x < width; ++x) {
                const uint64_t i = (uint64_t{s} * height + y) * width + x;
                float jx, jy, l0 = 0.5f, l1 = 0.5f;
                if (grid > 0) {
                    jx = (static_cast<float>(s % grid) + 0.5f) / static_cast<float>(grid);
                    jy = (static_cast<float>(s / grid) + 0.5f) / static_cast<float>(grid);
                } else {
                    jx = uniform(i, 0);
                    jy = uniform(i, 1);
                    l0 = uniform(i, 2);
                    l1 = uniform(i, 3);
                }
                Camera c = camera;
                if (grid > 0) c.lens_radius = 0.0f;
                set.rays[i] = camera_ray(c, x, y, jx, jy, l0, l1);
                set.rays[i].alpha_seed = static_cast<uint32_t>(i);
            }
        }
    }
    return set;
}

RaySet make_peer_camera_rays(Vec3 eye, Vec3 target) {
    RaySet set;
    set.kind = "tinybvh";
    const Vec3 view = normalize(target - eye);
    const Vec3 right = normalize(cross(Vec3{0.0f, 1.0f, 0.0f}, view));
    const Vec3 up = cross(view, right) * 0.8f;
    const Vec3 c = eye + view * 2.0f;
    const Vec3 p1 = c - right + up, p2 = c + right + up, p3 = c - right - up;
    constexpr uint32_t kW = 480, kH = 320;
    set.rays.resize(kW * kH * 16);
    for (uint32_t ty = 0; ty < kH / 4; ++ty) {
        for (uint32_t tx = 0; tx < kW / 4; ++tx) {
            for (uint32_t y = 0; y < 4; ++y) {
                for (uint32_t x = 0; x < 4; ++x) {
                    const uint32_t px = tx * 4 + x, py = ty * 4 + y;
                    for (uint32_t s = 0; s < 16; ++s) {
                        const float u = static_cast<float>(4 * px + (s & 3)) / 1920.0f;
                        const float v = static_cast<float>(4 * py + (s >> 2)) / 1280.0f;
                        const Vec3 p = p1 + (p2 - p1) * u + (p3 - p1) * v;
                        const uint32_t i = ((ty * (kW / 4) + tx) * 16 + y * 4 + x) * 16 + s;
                        Ray& r = set.rays[i];
                        r.origin = eye;
                        r.direction = normalize(p - eye);
                        r.alpha_seed = i;
                    }
                }
            }
        }
    }
    return set;
}

RaySet make_diffuse_rays(const SceneView& scene, std::span<const Ray> primary, std::span<const TraceHit> hits) {
    RaySet set;
    set.kind = "diffuse";
    set.rays.reserve(primary.size());
    for (size_t i = 0; i < primary.size(); ++i) {
        if (hits[i].primitive == format::kNone) continue;
        Vec3 p, n;
        hit_frame(scene, primary[i], hits[i], p, n);
        const Vec3 local = sample_cosine_hemisphere(uniform(i, 4), uniform(i, 5));
        Ray r;
        r.origin = offset_ray_origin(p, n);
        r.direction = normalize(Frame::from_normal(n).to_world(local));
        r.alpha_seed = static_cast<uint32_t>(i) ^ 0x5bd1e995u;
        set.rays.push_back(r);
    }
    return set;
}

RaySet make_shadow_rays(const SceneView& scene, std::span<const Ray> primary, std::span<const TraceHit> hits) {
    RaySet set;
    set.kind = "shadow";
    set.any_hit = true;
    if (scene.light_count == 0) return set;
    set.rays.reserve(primary.size());
    for (size_t i = 0; i < primary.size(); ++i) {
        if (hits[i].primitive == format::kNone) continue;
        Vec3 p, n;
        hit_frame(scene, primary[i], hits[i], p, n);
        float pmf = 0.0f;
        const uint32_t light = scene.light_alias != nullptr
                                   ? light_pick(scene, uniform(i, 6), pmf)
                                   : std::min(scene.light_count - 1u, static_cast<uint32_t>(uniform(i, 6) * static_cast<float>(scene.light_count)));
        const Vec3 origin = offset_ray_origin(p, n);
        const LightPoint lp = light_sample_point(scene, scene.lights[light], origin, uniform(i, 7), uniform(i, 8));
        if (!lp.valid) continue;
        // As next-event estimation does (nee.h): the end point moved off the light towards the
        // origin, the segment up to it traced with t in (0, 1).
        const Vec3 towards = dot(lp.normal, origin - lp.position) >= 0.0f ? lp.normal : -lp.normal;
        Ray r;
        r.origin = origin;
        r.direction = offset_ray_origin(lp.position, towards) - origin;
        r.t_max = 1.0f;
        r.alpha_seed = static_cast<uint32_t>(i) ^ 0x27d4eb2du;
        set.rays.push_back(r);
    }
    return set;
}

Status read_ray_file(const std::string& path, RaySet& out) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) return Status::error(path + ": cannot open the ray file");
    const std::streamoff size = in.tellg();
    if (size <= 0 || size % 32 != 0) {
        return Status::error(path + ": " + std::to_string(size) + " bytes is not a whole number of 32-byte rays");
    }
    in.seekg(0);
    std::vector<float> v(static_cast<size_t>(size) / 4);
    in.read(reinterpret_cast<char*>(v.data()), size);
    if (!in) return Status::error(path + ": read failed");
    out.kind = "file";
    out.any_hit = false;
    out.rays.resize(v.size() / 8);
    for (size_t i = 0; i < out.rays.size(); ++i) {
        const float* f = &v[i * 8];
        for (int k = 0; k < 8; ++k) {
            if (std::isnan(f[k])) return Status::error(path + ": ray " + std::to_string(i) + ": NaN in field " + std::to_string(k));
        }
        if (f[6] != 0.0f) return Status::error(path + ": ray " + std::to_string(i) + ": tmin " + std::to_string(f[6]) + " (Kiln traces (0, tmax))");
        if (!(f[7] > 0.0f)) return Status::error(path + ": ray " + std::to_string(i) + ": tmax must be > 0");
        if (f[3] == 0.0f && f[4] == 0.0f && f[5] == 0.0f) return Status::error(path + ": ray " + std::to_string(i) + ": zero direction");
        Ray& r = out.rays[i];
        r.origin = {f[0], f[1], f[2]};
        r.direction = {f[3], f[4], f[5]};
        r.t_max = f[7];
        r.alpha_seed = static_cast<uint32_t>(i);
    }
    return Status::success();
}

Status write_ray_file(const std::string& path, std::span<const Ray> rays) {
    std::vector<float> v;
    v.reserve(rays.size() * 8);
    for (const Ray& r : rays) {
        const float f[8] = {r.origin.x, r.origin.y, r.origin.z, r.direction.x, r.direction.y, r.direction.z, 0.0f, r.t_max};
        v.insert(v.end(), f, f + 8);
    }
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * 4));
    if (!out) return Status::error(path + ": write failed");
    return Status::success();
}

double trace_cpu(const SceneView& scene, CpuLayout layout, const RaySet& set, uint32_t threads,
                 std::vector<TraceHit>& hits, std::vector<uint32_t>& occluded) {
    const size_t n = set.rays.size();
    if (set.any_hit) {
        occluded.assign(n, 0u);
    } else {
        hits.assign(n, pack_hit(false, Hit{}));
    }
    constexpr size_t kChunk = 4096;
    std::atomic<size_t> next{0};
    const auto t0 = std::chrono::steady_clock::now();
    format::run_on_threads(std::max(1u, threads), [&](uint32_t) {
        for (;;) {
            const size_t b = next.fetch_add(kChunk);
            if (b >= n) return;
            for (size_t i = b; i < std::min(n, b + kChunk); ++i) {
                const Ray& r = set.rays[i];
                if (set.any_hit) {
                    bool o = false;
                    switch (layout) {
                    case CpuLayout::Reference: o = intersect_any(scene, r); break;
                    case CpuLayout::Trace: o = scene_trace_any(scene, r, nullptr); break;
                    case CpuLayout::Wide: o = intersect_any_wide(scene, r); break;
                    }
                    occluded[i] = o ? 1u : 0u;
                } else {
                    Hit h;
                    bool f = false;
                    switch (layout) {
                    case CpuLayout::Reference: f = intersect_closest(scene, r, h); break;
                    case CpuLayout::Trace: f = scene_trace_closest(scene, r, h, nullptr); break;
                    case CpuLayout::Wide: f = intersect_closest_wide(scene, r, h); break;
                    }
                    hits[i] = pack_hit(f, h);
                }
            }
        }
    });
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

HitAgreement compare_closest(std::span<const Ray> rays, std::span<const TraceHit> oracle, std::span<const TraceHit> got,
                             float relative_t, std::vector<size_t>* disagreeing) {
    HitAgreement g;
    g.rays = oracle.size();
    for (size_t i = 0; i < oracle.size(); ++i) {
        const bool ho = oracle[i].primitive != format::kNone;
        const bool hg = i < got.size() && got[i].primitive != format::kNone;
        g.hits += ho ? 1u : 0u;
        if (!ho && !hg) {
            ++g.same;
            continue;
        }
        if (ho != hg) {
            ++g.mismatches;
            if (disagreeing) disagreeing->push_back(i);
            continue;
        }
        const double a = oracle[i].t, b = got[i].t;
        double reach = 0.0; // |o| / |d| in max norms: the origin's distance in t units
        if (i < rays.size()) {
            const Ray& r = rays[i];
            const double d = std::max({std::fabs(r.direction.x), std::fabs(r.direction.y), std::fabs(r.direction.z)});
            const double o = std::max({std::fabs(r.origin.x), std::fabs(r.origin.y), std::fabs(r.origin.z)});
            reach = d > 0.0 ? o / d : 0.0;
        }
        const double rel = std::fabs(a - b) / (std::max(a, b) + reach);
        if (rel > static_cast<double>(relative_t)) {
            ++g.mismatches;
            if (disagreeing) disagreeing->push_back(i);
            continue;
        }
        g.max_relative_t = std::max(g.max_relative_t, rel);
        if (oracle[i].primitive == got[i].primitive && oracle[i].instance == got[i].instance) {
            ++g.same;
        } else {
            ++g.ties;
        }
    }
    return g;
}

HitAgreement compare_any(std::span<const uint32_t> oracle, std::span<const uint32_t> got,
                         std::vector<size_t>* disagreeing) {
    HitAgreement g;
    g.rays = oracle.size();
    for (size_t i = 0; i < oracle.size(); ++i) {
        g.hits += oracle[i];
        if (i < got.size() && oracle[i] == got[i]) {
            ++g.same;
        } else {
            ++g.mismatches;
            if (disagreeing) disagreeing->push_back(i);
        }
    }
    return g;
}

namespace {

std::string describe_hit(std::span<const TraceHit> hits, size_t i) {
    if (i >= hits.size()) return "(none)";
    const TraceHit& h = hits[i];
    if (h.primitive == format::kNone) return "miss";
    char text[96];
    std::snprintf(text, sizeof text, "%s %u inst %u t %.9g", (h.primitive & kTraceHitAnalytic) ? "analytic" : "triangle",
                  h.primitive & ~kTraceHitAnalytic, h.instance, static_cast<double>(h.t));
    return text;
}

} // namespace

std::string describe_rays(const RaySet& set, std::span<const size_t> which, std::span<const TraceHit> oracle,
                          std::span<const TraceHit> got, std::span<const uint32_t> oracle_occluded,
                          std::span<const uint32_t> got_occluded, size_t max) {
    std::string out;
    for (size_t k = 0; k < which.size() && k < max; ++k) {
        const size_t i = which[k];
        const Ray& r = set.rays[i];
        char text[256];
        std::snprintf(text, sizeof text, "ray %zu o (%.9g %.9g %.9g) d (%.9g %.9g %.9g) t_max %.9g: ", i,
                      static_cast<double>(r.origin.x), static_cast<double>(r.origin.y), static_cast<double>(r.origin.z),
                      static_cast<double>(r.direction.x), static_cast<double>(r.direction.y),
                      static_cast<double>(r.direction.z), static_cast<double>(r.t_max));
        out += text;
        if (set.any_hit) {
            out += "oracle " + std::string(i < oracle_occluded.size() && oracle_occluded[i] ? "occluded" : "clear") +
                   ", got " + (i < got_occluded.size() && got_occluded[i] ? "occluded" : "clear");
        } else {
            out += "oracle " + describe_hit(oracle, i) + ", got " + describe_hit(got, i);
        }
        out += "\n";
    }
    if (which.size() > max) out += "... and " + std::to_string(which.size() - max) + " more\n";
    return out;
}

} // namespace kiln::bench
