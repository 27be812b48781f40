// The CUDA trace kernels (runtime/cuda/trace_kernels.h) against the CPU reference traversal on
// camera, diffuse and shadow rays of every compiled scene (KILN_GPU_SCENES), for every layout the
// file has. Needs a CUDA device; skips cleanly without one.

#include "bench/trace/trace_gpu.h"
#include "bench/trace/trace_rays.h"
#include "format/reader.h"
#include "runtime/host/scene_loader.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace kiln {
namespace {

TEST(CudaTrace, EveryLayoutMatchesTheCpuReference) {
    if (Status s = bench::GpuTracer::probe(); !s.ok()) GTEST_SKIP() << s.message();
    const char* dir = std::getenv("KILN_GPU_SCENES");
    if (dir == nullptr || !std::filesystem::is_directory(dir)) GTEST_SKIP() << "set KILN_GPU_SCENES to a directory of .kiln files";
    int scenes = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        if (e.path().extension() != ".kiln") continue;
        SCOPED_TRACE(e.path().string());
        format::KilnFile file;
        ASSERT_TRUE(format::KilnFile::open(e.path().string(), file).ok());
        SceneView view;
        ASSERT_TRUE(host::make_scene_view(file, view).ok());
        bench::GpuTracer gpu;
        ASSERT_TRUE(gpu.init(view).ok());
        bench::RaySet primary = bench::make_camera_rays(view, 128, 96, 2, 0);
        std::vector<TraceHit> hits;
        std::vector<uint32_t> occ;
        bench::trace_cpu(view, bench::CpuLayout::Reference, primary, 4, hits, occ);
        const bench::RaySet sets[3] = {primary, bench::make_diffuse_rays(view, primary.rays, hits),
                                       bench::make_shadow_rays(view, primary.rays, hits)};
        for (const bench::RaySet& set : sets) {
            if (set.rays.empty()) continue;
            SCOPED_TRACE(set.kind);
            std::vector<TraceHit> oracle;
            std::vector<uint32_t> oracle_occ;
            bench::trace_cpu(view, bench::CpuLayout::Reference, set, 4, oracle, oracle_occ);
            for (auto layout : {bench::GpuLayout::Reference, bench::GpuLayout::Trace, bench::GpuLayout::Wide}) {
                if (!gpu.has(layout)) continue;
                SCOPED_TRACE(static_cast<int>(layout));
                bench::GpuRun run;
                for (bool loose : {false, true}) {
                    const Status s = gpu.run(layout, loose, set, 0, 1, run);
                    ASSERT_TRUE(s.ok()) << s.message();
                    std::vector<size_t> which;
                    const bench::HitAgreement g = set.any_hit ? bench::compare_any(oracle_occ, run.occluded, &which)
                                                              : bench::compare_closest(set.rays, oracle, run.hits, 1e-5f, &which);
                    // Device rounding (FMA contraction) may move a hit across a silhouette edge: at
                    // most one ray in 10^4 of a set, and never more than a handful. (t is compared
                    // relative to t + |o| / |d|: short hits near a room's corner differ by ulps of
                    // the coordinates, 5e-5 of t on microfacets.)
                    EXPECT_LE(g.mismatches, 2u + set.rays.size() / 10000)
                        << g.mismatches << " of " << set.rays.size() << "\n"
                        << bench::describe_rays(set, which, oracle, run.hits, oracle_occ, run.occluded, 8);
                }
            }
        }
        ++scenes;
    }
    if (scenes == 0) GTEST_SKIP() << "no .kiln files in " << dir;
}

} // namespace
} // namespace kiln
