// Checkpoints (runtime/app/checkpoint.h): a render saved, written, read back and continued is
// bit-identical to an uninterrupted one; other scenes, settings and versions are refused; a damaged
// file is detected.

#include "format/checksum.h"
#include "format/reader.h"
#include "runtime/app/backend.h"
#include "runtime/app/checkpoint.h"
#include "runtime/host/scene_loader.h"
#include "tests/backend_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>

namespace {

using namespace kiln;

using test::bit_identical;

class CheckpointTest : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = test::temp_dir(std::string("checkpoint-") +
                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
        const Status s = format::KilnFile::open((test::source_dir() / "tests/data/golden_tiny.kiln").string(), file_);
        ASSERT_TRUE(s.ok()) << s.message();
        ASSERT_TRUE(host::make_scene_view(file_, view_).ok());
        settings_.width = 24;
        settings_.height = 16;
        settings_.max_depth = 5;
        settings_.seed = 3;
        options_.kind = "cpu";
        options_.threads = 2;
        options_.aov_mask = host::kAllAovs;
        options_.verbose = false;
    }
    std::unique_ptr<app::RenderBackend> backend(uint32_t threads) {
        app::BackendOptions o = options_;
        o.threads = threads;
        std::unique_ptr<app::RenderBackend> b;
        const Status s = app::make_backend(view_, settings_, o, b);
        EXPECT_TRUE(s.ok()) << s.message();
        return b;
    }
    app::Checkpoint checkpoint_of(const app::RenderBackend& b) {
        app::Checkpoint c;
        c.scene_bytes = file_.file_bytes().size();
        c.scene_hash = format::xxhash64(file_.file_bytes().data(), file_.file_bytes().size());
        c.tool_version = KILN_VERSION;
        c.settings = app::render_settings_key({{"seed", "3"}, {"depth", "5"}});
        c.width = settings_.width;
        c.height = settings_.height;
        c.spp_target = 9;
        EXPECT_TRUE(b.save_state(c.state).ok());
        return c;
    }
    std::filesystem::path dir_;
    format::KilnFile file_;
    SceneView view_;
    RenderSettings settings_;
    app::BackendOptions options_;
};

TEST_F(CheckpointTest, ResumedCpuRenderIsBitIdentical) {
    auto whole = backend(2);
    ASSERT_TRUE(whole->render_samples(9).ok());

    auto first = backend(1);
    ASSERT_TRUE(first->render_samples(2).ok());
    ASSERT_TRUE(first->render_samples(4).ok());
    const std::string path = (dir_ / "a.ckpt").string();
    ASSERT_TRUE(app::write_checkpoint(path, checkpoint_of(*first)).ok());

    app::Checkpoint read;
    const Status rs = app::read_checkpoint(path, read);
    ASSERT_TRUE(rs.ok()) << rs.message();
    EXPECT_EQ(read.state.samples_done, 4u);
    auto second = backend(3);
    ASSERT_TRUE(second->load_state(read.state).ok());
    ASSERT_TRUE(second->render_samples(9).ok());

    test::expect_same_outputs(*whole, *second);
}

TEST_F(CheckpointTest, OtherSceneSettingsOrVersionAreRefused) {
    auto b = backend(1);
    ASSERT_TRUE(b->render_samples(1).ok());
    const app::Checkpoint c = checkpoint_of(*b);
    EXPECT_TRUE(app::check_checkpoint_matches(c, "c", c.scene_hash, c.scene_bytes, c.settings).ok());
    const Status scene = app::check_checkpoint_matches(c, "c", c.scene_hash ^ 1, c.scene_bytes, c.settings);
    EXPECT_NE(scene.message().find("another .kiln"), std::string::npos) << scene.message();
    const Status settings = app::check_checkpoint_matches(c, "c", c.scene_hash, c.scene_bytes,
                                                          app::render_settings_key({{"seed", "4"}, {"depth", "5"}}));
    EXPECT_NE(settings.message().find("'seed=3', this render 'seed=4'"), std::string::npos) << settings.message();
    app::Checkpoint old = c;
    old.tool_version = "0.0.0-old";
    const Status version = app::check_checkpoint_matches(old, "c", c.scene_hash, c.scene_bytes, c.settings);
    EXPECT_NE(version.message().find("0.0.0-old"), std::string::npos) << version.message();
}

TEST_F(CheckpointTest, DamagedFilesAreDetected) {
    auto b = backend(1);
    ASSERT_TRUE(b->render_samples(1).ok());
    const std::string path = (dir_ / "a.ckpt").string();
    ASSERT_TRUE(app::write_checkpoint(path, checkpoint_of(*b)).ok());
    std::ifstream in(path, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 200u);
    // Every byte matters: flip a few spread over the file, and cut it short.
    for (size_t at : {size_t{3}, size_t{40}, bytes.size() / 2, bytes.size() - 1}) {
        std::vector<char> bad = bytes;
        bad[at] ^= 0x10;
        const std::string p = (dir_ / "bad.ckpt").string();
        std::ofstream(p, std::ios::binary).write(bad.data(), static_cast<std::streamsize>(bad.size()));
        app::Checkpoint c;
        EXPECT_FALSE(app::read_checkpoint(p, c).ok()) << "byte " << at;
    }
    const std::string p = (dir_ / "short.ckpt").string();
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 9));
    app::Checkpoint c;
    EXPECT_FALSE(app::read_checkpoint(p, c).ok());
}

TEST_F(CheckpointTest, LoadingMismatchedBuffersFails) {
    auto b = backend(1);
    ASSERT_TRUE(b->render_samples(1).ok());
    app::AccumulationState s;
    ASSERT_TRUE(b->save_state(s).ok());
    s.radiance.pop_back();
    EXPECT_FALSE(backend(1)->load_state(s).ok());
    ASSERT_TRUE(b->save_state(s).ok());
    s.aovs[static_cast<uint32_t>(host::Aov::Depth)].clear();
    EXPECT_FALSE(backend(1)->load_state(s).ok());
    auto started = backend(1);
    ASSERT_TRUE(started->render_samples(1).ok());
    ASSERT_TRUE(b->save_state(s).ok());
    EXPECT_FALSE(started->load_state(s).ok()) << "a backend that already rendered must refuse";
}

} // namespace
