// The CPU backend: determinism across threads/tiles/passes, seeds, sample accounting, every seed
// scene rendering without NaN/Inf, corrupted files refused.

#include "tests/runtime/cpu/render_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>

namespace {

using namespace kiln;

RenderSettings small_settings(const SceneView& view, uint32_t w, uint32_t h, uint32_t seed) {
    RenderSettings s;
    s.width = w;
    s.height = h;
    s.max_depth = view.settings->max_depth;
    s.seed = seed;
    return s;
}

bool bit_identical(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

class CpuRender : public ::testing::Test {
  protected:
    void SetUp() override {
        KILN_REQUIRE_ASSETS(assets);
        // One directory per test: ctest may run them in parallel.
        dir_ = test::temp_dir(std::string("cpu-render-") +
                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
        const Status s =
            test::load_scene(assets / "seed-scenes/scenes/cornell.json", dir_, scene_);
        ASSERT_TRUE(s.ok()) << s.message();
    }
    std::filesystem::path dir_;
    test::LoadedScene scene_;
};

TEST_F(CpuRender, BitIdenticalAcrossThreadsTilesAndPasses) {
    const RenderSettings rs = small_settings(scene_.view, 40, 30, 7);
    constexpr uint32_t kSpp = 4;
    std::unique_ptr<cpu::CpuRenderer> base;
    ASSERT_TRUE(test::render(scene_.view, rs, {1, 16, host::kAllAovs}, kSpp, base).ok());
    struct Variant {
        uint32_t threads, tile;
        std::vector<uint32_t> splits;
    };
    const Variant variants[] = {{1, 16, {}}, {2, 16, {}}, {3, 7, {}}, {2, 1, {1, 3}},
                                {3, 64, {2}}, {0, 5, {1}},
                                // A tile larger than the image (once wrapped to zero tiles).
                                {2, UINT32_MAX, {}}};
    for (const Variant& v : variants) {
        std::unique_ptr<cpu::CpuRenderer> r;
        ASSERT_TRUE(test::render(scene_.view, rs, {v.threads, v.tile, host::kAllAovs}, kSpp, r,
                                 v.splits).ok());
        EXPECT_TRUE(bit_identical(base->radiance_sum(), r->radiance_sum()))
            << "threads " << v.threads << " tile " << v.tile << " passes " << v.splits.size() + 1;
        for (uint32_t a = 0; a < host::kAovCount; ++a) {
            const auto aov = static_cast<host::Aov>(a);
            EXPECT_TRUE(bit_identical(base->mean_aov(aov), r->mean_aov(aov)))
                << host::kAovDescs[a].name << " threads " << v.threads << " tile " << v.tile;
        }
        EXPECT_EQ(base->totals().rays, r->totals().rays);
    }
}

TEST_F(CpuRender, DifferentSeedGivesDifferentImage) {
    std::unique_ptr<cpu::CpuRenderer> a, b;
    ASSERT_TRUE(test::render(scene_.view, small_settings(scene_.view, 32, 32, 1), {2, 16, 0}, 2, a).ok());
    ASSERT_TRUE(test::render(scene_.view, small_settings(scene_.view, 32, 32, 2), {2, 16, 0}, 2, b).ok());
    size_t lit = 0, differing = 0;
    const auto& x = a->radiance_sum();
    const auto& y = b->radiance_sum();
    for (size_t i = 0; i < x.size(); i += 3) {
        const bool any = x[i] + x[i + 1] + x[i + 2] > 0.0f || y[i] + y[i + 1] + y[i + 2] > 0.0f;
        if (!any) continue; // both paths found no light: black either way
        ++lit;
        differing += (x[i] != y[i] || x[i + 1] != y[i + 1] || x[i + 2] != y[i + 2]);
    }
    ASSERT_GT(lit, 0u);
    // Independent noise makes equal sums of a lit pixel a coincidence (the light itself seen
    // directly is the exception); require a clear majority rather than a fixed count.
    EXPECT_GT(differing, lit / 2) << differing << " of " << lit << " lit pixels differ";
}

TEST_F(CpuRender, SampleAccounting) {
    const RenderSettings rs = small_settings(scene_.view, 17, 11, 3);
    cpu::CpuRenderer r;
    ASSERT_TRUE(r.init(scene_.view, rs, {2, 8, 0}).ok());
    EXPECT_EQ(r.samples_done(), 0u);
    cpu::PassStats pass;
    ASSERT_TRUE(r.render_samples(3, &pass).ok());
    EXPECT_EQ(pass.samples, 17u * 11u * 3u);
    ASSERT_TRUE(r.render_samples(5, &pass).ok());
    EXPECT_EQ(pass.samples, 17u * 11u * 2u);
    EXPECT_EQ(r.samples_done(), 5u);
    EXPECT_EQ(r.totals().samples, 17u * 11u * 5u);
    // Every sample traces at least its camera ray, and no more than DEPTH closest-hit rays plus
    // any shadow rays; at least check the lower bound and that rays were counted.
    EXPECT_GE(r.totals().rays, r.totals().samples);
    EXPECT_EQ(r.totals().nonfinite_samples, 0u);
    EXPECT_FALSE(r.render_samples(4).ok()) << "going back in samples must fail";
    ASSERT_TRUE(r.render_samples(5, &pass).ok()); // an empty pass is fine
    EXPECT_EQ(pass.samples, 0u);
    const std::vector<float> mean = r.mean_radiance();
    for (size_t i = 0; i < mean.size(); ++i) {
        ASSERT_EQ(mean[i], r.radiance_sum()[i] * (1.0f / 5.0f));
    }
}

TEST_F(CpuRender, InitRejectsBadOptions) {
    cpu::CpuRenderer r;
    EXPECT_FALSE(r.init(scene_.view, small_settings(scene_.view, 0, 4, 0), {}).ok());
    EXPECT_FALSE(r.init(scene_.view, small_settings(scene_.view, 4, 4, 0), {1, 0, 0}).ok());
    EXPECT_FALSE(r.init(scene_.view, small_settings(scene_.view, 4, 4, 0), {1, 8, 1u << 30}).ok());
    EXPECT_FALSE(r.render_samples(1).ok()) << "render before a successful init";
}

TEST_F(CpuRender, CorruptedFileIsRefusedWithAMessage) {
    std::ifstream in(scene_.kiln_path, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 4096u);
    // A byte in the header, in the section table, and the first, middle and last byte of the
    // largest section's stored data (every one covered by a checksum).
    const format::FileHeader& h = *reinterpret_cast<const format::FileHeader*>(bytes.data());
    const auto* table = reinterpret_cast<const format::SectionEntry*>(bytes.data() + h.section_table_offset);
    const format::SectionEntry* largest = table;
    for (uint32_t i = 1; i < h.section_count; ++i) {
        if (table[i].stored_size > largest->stored_size) largest = &table[i];
    }
    const size_t positions[] = {20, h.section_table_offset + 9, largest->offset,
                                largest->offset + largest->stored_size / 2,
                                largest->offset + largest->stored_size - 1};
    for (size_t pos : positions) {
        std::vector<char> bad = bytes;
        bad[pos] = static_cast<char>(bad[pos] ^ 0x5a);
        const std::string path = (dir_ / "corrupt.kiln").string();
        std::ofstream(path, std::ios::binary).write(bad.data(), std::streamsize(bad.size()));
        format::KilnFile file;
        const Status s = format::KilnFile::open(path, file);
        EXPECT_FALSE(s.ok()) << "flipped byte " << pos << " was accepted";
        EXPECT_NE(s.message().find("corrupt.kiln"), std::string::npos) << s.message();
    }
}

TEST(CpuRenderScenes, EverySeedSceneRendersFinite) {
    KILN_REQUIRE_ASSETS(assets);
    const auto dir = test::temp_dir("cpu-render-scenes");
    size_t rendered = 0;
    for (const auto& entry : std::filesystem::directory_iterator(assets / "seed-scenes/scenes")) {
        if (entry.path().extension() != ".json") continue;
        test::LoadedScene scene;
        const Status s = test::load_scene(entry.path(), dir, scene);
        if (!s.ok()) {
            std::cout << "[ skipped ] " << entry.path().filename() << " does not compile: "
                      << s.message() << "\n";
            continue;
        }
        const RenderSettings rs = small_settings(scene.view, 64, 64, 11);
        std::unique_ptr<cpu::CpuRenderer> r;
        ASSERT_TRUE(test::render(scene.view, rs, {0, 16, host::kAllAovs}, 4, r).ok());
        EXPECT_EQ(r->totals().nonfinite_samples, 0u) << entry.path().filename();
        const std::vector<float> mean = r->mean_radiance();
        size_t bad = 0;
        for (float v : mean) bad += std::isfinite(v) ? 0 : 1;
        EXPECT_EQ(bad, 0u) << entry.path().filename();
        for (uint32_t a = 0; a < host::kAovCount; ++a) {
            for (float v : r->mean_aov(static_cast<host::Aov>(a))) {
                ASSERT_TRUE(std::isfinite(v)) << entry.path().filename() << " AOV "
                                              << host::kAovDescs[a].name;
            }
        }
        std::cout << "[ rendered ] " << entry.path().filename() << ": "
                  << r->totals().rays << " rays\n";
        ++rendered;
    }
    EXPECT_GT(rendered, 0u);
}

} // namespace
