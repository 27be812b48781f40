// kiln-render --display-server end to end: the tool renders a small scene while a local listener
// (tests/app/tev_listener.h) decodes what it sends; the final update must equal the written EXR,
// bit for bit, and a viewer that is absent or goes away must not stop the render.

#include "tests/app/tev_listener.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>
#include <tinyexr.h>

#include <bit>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <sys/wait.h>

namespace kiln::test {
namespace {

namespace fs = std::filesystem;

struct RenderRun {
    int exit_code = -1;
    std::string err; ///< its stderr
};

/// Runs kiln-render on the tiny golden scene with `args`, stderr captured.
RenderRun render(const fs::path& dir, const std::string& args) {
    const fs::path err = dir / "stderr.txt";
    const std::string cmd = std::string(KILN_RENDER_EXE) + " " +
                            (source_dir() / "tests/data/golden_tiny.kiln").string() + " " + args +
                            " 2> " + err.string();
    RenderRun r;
    const int status = std::system(cmd.c_str());
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::ifstream in(err);
    std::stringstream s;
    s << in.rdbuf();
    r.err = s.str();
    return r;
}

/// Every channel of a float EXR, by name (tinyexr, as tests/runtime/cpu/test_image_writer.cpp).
bool read_exr(const fs::path& path, int& w, int& h, std::map<std::string, std::vector<float>>& out) {
    EXRVersion version;
    EXRHeader header;
    InitEXRHeader(&header);
    const char* err = nullptr;
    if (ParseEXRVersionFromFile(&version, path.c_str()) != TINYEXR_SUCCESS ||
        ParseEXRHeaderFromFile(&header, &version, path.c_str(), &err) != TINYEXR_SUCCESS) {
        FreeEXRErrorMessage(err);
        return false;
    }
    EXRImage image;
    InitEXRImage(&image);
    if (LoadEXRImageFromFile(&image, &header, path.c_str(), &err) != TINYEXR_SUCCESS) {
        FreeEXRErrorMessage(err);
        FreeEXRHeader(&header);
        return false;
    }
    w = image.width;
    h = image.height;
    for (int c = 0; c < header.num_channels; ++c) {
        const float* p = reinterpret_cast<const float*>(image.images[c]);
        out[header.channels[c].name].assign(p, p + size_t(w) * size_t(h));
    }
    FreeEXRImage(&image);
    FreeEXRHeader(&header);
    return true;
}

/// The viewer's image is the EXR's pixels, bit for bit, in every channel it was sent.
void expect_image_equals_exr(const TevImage& image, const fs::path& exr,
                             const std::vector<std::string>& channels) {
    int w = 0, h = 0;
    std::map<std::string, std::vector<float>> file;
    ASSERT_TRUE(read_exr(exr, w, h, file)) << exr;
    ASSERT_TRUE(image.error.empty()) << image.error;
    EXPECT_EQ(image.name, exr.string());
    EXPECT_EQ(image.width, w);
    EXPECT_EQ(image.height, h);
    ASSERT_EQ(image.channels, channels);
    for (const std::string& c : channels) {
        ASSERT_TRUE(file.count(c)) << c << " not in " << exr;
        const std::vector<float>& want = file.at(c);
        const std::vector<float>& got = image.values.at(c);
        ASSERT_EQ(got.size(), want.size());
        for (size_t i = 0; i < want.size(); ++i)
            ASSERT_EQ(std::bit_cast<uint32_t>(got[i]), std::bit_cast<uint32_t>(want[i]))
                << c << " pixel " << i;
    }
}

size_t count_of(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

TEST(DisplayRender, CreatesTheImageAndEndsWithTheWrittenExrPixels) {
    TevListener listener;
    ASSERT_NE(listener.port(), 0);
    const fs::path dir = temp_dir("display-final");
    const fs::path exr = dir / "out.exr";
    // A long interval: the first pass's image goes out on connecting, the last one only at the end.
    const RenderRun r = render(dir, "-q --spp 16 --res 40x30 --aov albedo,depth --display-aov albedo "
                              "--display-interval 100 --display-server 127.0.0.1:" +
                                  std::to_string(listener.port()) + " -o " + exr.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err, "");
    ASSERT_TRUE(listener.wait([](const auto& images) { return !images.empty() && images[0].closed; }));
    const std::vector<TevImage> images = listener.images();
    ASSERT_EQ(images.size(), 1u);
    EXPECT_GE(images[0].updates, 1u);
    expect_image_equals_exr(images[0], exr,
                            {"R", "G", "B", "albedo.R", "albedo.G", "albedo.B"});
}

TEST(DisplayRender, WithoutAViewerWarnsOnceAndRenders) {
    const fs::path dir = temp_dir("display-absent");
    const fs::path exr = dir / "out.exr";
    const RenderRun r = render(dir, "-q --spp 200 --res 40x30 --display-interval 0.01 "
                              "--display-server 127.0.0.1:" +
                                  std::to_string(unused_port()) + " -o " + exr.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count_of(r.err, "warning: display server 127.0.0.1:"), 1u) << r.err;
    EXPECT_EQ(count_of(r.err, ": connection refused; retrying"), 1u) << r.err;
    EXPECT_TRUE(fs::is_regular_file(exr));
}

TEST(DisplayRender, AViewerThatClosesMidRenderDoesNotStopIt) {
    TevListener listener(2); // closes after CreateImage and the first update
    const fs::path dir = temp_dir("display-gone");
    const fs::path exr = dir / "out.exr";
    const RenderRun r = render(dir, "-q --spp 2000 --res 40x30 --display-interval 0.05 "
                              "--display-server 127.0.0.1:" +
                                  std::to_string(listener.port()) + " -o " + exr.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count_of(r.err, ": connection lost ("), 1u) << r.err;
    ASSERT_TRUE(fs::is_regular_file(exr));
    // The last image goes to a new connection (made at the end at the latest).
    ASSERT_TRUE(listener.wait([](const auto& images) { return images.size() >= 2 && images.back().closed; }));
    expect_image_equals_exr(listener.images().back(), exr, {"R", "G", "B"});
}

TEST(DisplayRender, BadAddressAndAovAreUsageErrors) {
    const fs::path dir = temp_dir("display-usage");
    RenderRun r = render(dir, "--display-server localhost:99999 -o " + (dir / "a.exr").string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("--display-server: the port must be a number from 1 to 65535"),
              std::string::npos)
        << r.err;
    r = render(dir, "--display-server localhost --display-aov depth -o " + (dir / "b.exr").string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("--display-aov: 'depth' is not rendered; add it to --aov"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(dir / "a.exr"));
    EXPECT_FALSE(fs::exists(dir / "b.exr"));
}

} // namespace
} // namespace kiln::test
