// kiln-render --display-server: tev's packets byte by byte, the address and --display-aov checks,
// and the client against a local listener (final pixels, absent viewer, viewer gone mid-render).

#include "runtime/app/display_client.h"
#include "runtime/app/tev_protocol.h"
#include "tests/app/tev_listener.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>

namespace kiln::app {
namespace {

using test::TevImage;
using test::TevListener;
using test::TevPacket;

std::vector<uint8_t> bytes(std::initializer_list<int> list) {
    std::vector<uint8_t> out;
    for (int v : list) out.push_back(static_cast<uint8_t>(v));
    return out;
}

TEST(TevProtocol, CreateImageBytesFollowTevsLayout) {
    const std::vector<std::string> channels = {"R", "G"};
    const std::vector<uint8_t> p = tev_create_image("ab", true, 3, 258, channels);
    // length 25, type 4, focus 1, "ab\0", width 3, height 258, 2 channels, "R\0", "G\0"
    EXPECT_EQ(p, bytes({25, 0, 0, 0, 4, 1, 'a', 'b', 0, 3, 0, 0, 0, 2, 1, 0, 0, 2, 0, 0, 0, 'R',
                        0, 'G', 0}));
}

TEST(TevProtocol, CloseImageBytesFollowTevsLayout) {
    EXPECT_EQ(tev_close_image("x"), bytes({7, 0, 0, 0, 2, 'x', 0}));
}

TEST(TevProtocol, UpdateImageV3HeaderAndFloatsAreExact) {
    // Two channels interleaved over a 2x1 rectangle at (5, 7); floats whose bits must survive.
    const std::vector<TevChannel> channels = {{"albedo.R", 0, 2}, {"albedo.G", 1, 2}};
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<float> values = {-0.0f, 1.0e-40f, nan, 3.5f};
    ASSERT_EQ(tev_update_float_count(channels, 2), values.size());
    std::vector<uint8_t> p;
    tev_update_image("img", channels, 5, 7, 2, 1, values, p);
    EXPECT_EQ(p[4], 6); // UpdateImageV3
    EXPECT_EQ(p[5], 0); // no focus grab
    const size_t header = 4 + 1 + 1 + 4 + 4 + 9 + 9 + 16 + 16 + 16;
    ASSERT_EQ(p.size(), header + 16);
    TevPacket d;
    ASSERT_TRUE(test::decode_tev_packet(p, d));
    EXPECT_EQ(d.name, "img");
    EXPECT_EQ(d.channels, (std::vector<std::string>{"albedo.R", "albedo.G"}));
    EXPECT_EQ(d.x, 5);
    EXPECT_EQ(d.y, 7);
    EXPECT_EQ(d.width, 2);
    EXPECT_EQ(d.height, 1);
    EXPECT_EQ(d.offsets, (std::vector<int64_t>{0, 1}));
    EXPECT_EQ(d.strides, (std::vector<int64_t>{2, 2}));
    ASSERT_EQ(d.values.size(), values.size());
    for (size_t i = 0; i < values.size(); ++i)
        EXPECT_EQ(std::bit_cast<uint32_t>(d.values[i]), std::bit_cast<uint32_t>(values[i])) << i;
}

TEST(TevProtocol, UpdateBufferIsReusedWithoutLeftovers) {
    const std::vector<TevChannel> one = {{"Y", 0, 1}};
    std::vector<uint8_t> p;
    tev_update_image("a-long-name", one, 0, 0, 4, 1, std::vector<float>(4, 1.0f), p);
    tev_update_image("b", one, 0, 0, 1, 1, std::vector<float>(1, 2.0f), p);
    TevPacket d;
    ASSERT_TRUE(test::decode_tev_packet(p, d));
    EXPECT_EQ(d.name, "b");
    EXPECT_EQ(d.values, std::vector<float>{2.0f});
}

TEST(DisplayAddress, AcceptsHostPortHostAloneAndBracketedIpv6) {
    DisplayAddress a;
    ASSERT_EQ(parse_display_address("localhost:14158", a), "");
    EXPECT_EQ(a.host, "localhost");
    EXPECT_EQ(a.port, "14158");
    ASSERT_EQ(parse_display_address("render-box", a), "");
    EXPECT_EQ(a.port, "14158");
    ASSERT_EQ(parse_display_address("[::1]:9000", a), "");
    EXPECT_EQ(a.host, "::1");
    EXPECT_EQ(a.port, "9000");
    EXPECT_EQ(a.text(), "[::1]:9000");
    ASSERT_EQ(parse_display_address("127.0.0.1:00080", a), "");
    EXPECT_EQ(a.port, "80");
}

TEST(DisplayAddress, RefusesBadTextWithTheExpectedForm) {
    for (const char* bad : {"", ":14158", "host:", "host:0", "host:65536", "host:12ab", "::1:80",
                            "[::1", "[::1]x", "[]:80", "a b:80", "host:123456"}) {
        DisplayAddress a;
        const std::string e = parse_display_address(bad, a);
        EXPECT_NE(e.find("expected HOST:PORT"), std::string::npos) << bad << ": " << e;
    }
}

TEST(DisplayAovMask, DefaultsToTheRenderedAovsAndRefusesOthers) {
    const uint32_t rendered = host::aov_bit(host::Aov::Albedo) | host::aov_bit(host::Aov::Depth);
    uint32_t mask = 0;
    EXPECT_EQ(display_aov_mask({}, rendered, mask), "");
    EXPECT_EQ(mask, rendered);
    EXPECT_EQ(display_aov_mask({"none"}, rendered, mask), "");
    EXPECT_EQ(mask, 0u);
    EXPECT_EQ(display_aov_mask({"depth"}, rendered, mask), "");
    EXPECT_EQ(mask, host::aov_bit(host::Aov::Depth));
    EXPECT_NE(display_aov_mask({"normal"}, rendered, mask).find("add it to --aov"),
              std::string::npos);
    EXPECT_NE(display_aov_mask({"nope"}, rendered, mask).find("unknown AOV 'nope'"),
              std::string::npos);
    EXPECT_NE(display_aov_mask({"none", "depth"}, rendered, mask).find("unknown AOV 'none'"),
              std::string::npos);
}

TEST(DisplayChannels, AreRgbThenTheExrLayerNames) {
    const uint32_t mask = host::aov_bit(host::Aov::Normal) | host::aov_bit(host::Aov::Depth);
    EXPECT_EQ(display_channel_names(mask),
              (std::vector<std::string>{"R", "G", "B", "normal.X", "normal.Y", "normal.Z",
                                        "depth.Z"}));
}

/// A client of a small configuration that logs into `log`.
DisplayConfig config(uint16_t port, uint32_t w, uint32_t h, uint32_t aov_mask,
                     std::vector<std::string>& log, std::mutex& log_mutex) {
    DisplayConfig c;
    c.address = {"127.0.0.1", std::to_string(port)};
    c.image_name = "test.exr";
    c.width = w;
    c.height = h;
    c.aov_mask = aov_mask;
    c.interval_s = 0.0; // every offer is due: the tests wait on what the listener saw, not on time
    c.first_retry_s = 0.01;
    c.max_retry_s = 0.05;
    c.log = [&](const std::string& line) {
        std::lock_guard<std::mutex> lock(log_mutex);
        log.push_back(line);
    };
    return c;
}

/// Fills an image with values that differ by pixel, channel, layer and `frame`.
DisplayClient::Fill pattern(uint32_t w, uint32_t h, uint32_t aov_mask, float frame) {
    return [=](RenderedImage& image) {
        image.width = w;
        image.height = h;
        const size_t n = size_t{w} * h;
        image.rgb.resize(n * 3);
        for (size_t i = 0; i < image.rgb.size(); ++i)
            image.rgb[i] = frame + static_cast<float>(i) * 0.25f;
        for (uint32_t a = 0; a < host::kAovCount; ++a) {
            if ((aov_mask & (1u << a)) == 0)
                continue;
            image.aovs[a].resize(n * host::kAovDescs[a].channels);
            for (size_t i = 0; i < image.aovs[a].size(); ++i)
                image.aovs[a][i] = -frame - static_cast<float>(a * 1000 + i);
        }
        return Status::success();
    };
}

/// `image` holds exactly what `fill` writes, channel by channel.
void expect_image_is(const TevImage& image, uint32_t w, uint32_t h, uint32_t aov_mask,
                     const DisplayClient::Fill& fill) {
    RenderedImage want;
    ASSERT_TRUE(fill(want).ok());
    ASSERT_TRUE(image.error.empty()) << image.error;
    EXPECT_EQ(image.name, "test.exr");
    EXPECT_EQ(image.width, static_cast<int32_t>(w));
    EXPECT_EQ(image.height, static_cast<int32_t>(h));
    ASSERT_EQ(image.channels, display_channel_names(aov_mask));
    size_t channel = 0;
    for (int layer = -1; layer < static_cast<int>(host::kAovCount); ++layer) {
        if (layer >= 0 && (aov_mask & (1u << layer)) == 0)
            continue;
        const std::vector<float>& src = layer < 0 ? want.rgb : want.aovs[layer];
        const uint32_t count = layer < 0 ? 3 : host::kAovDescs[layer].channels;
        for (uint32_t c = 0; c < count; ++c, ++channel) {
            const std::vector<float>& got = image.values.at(image.channels[channel]);
            for (size_t p = 0; p < size_t{w} * h; ++p) {
                ASSERT_EQ(got[p], src[p * count + c])
                    << image.channels[channel] << " pixel " << p;
            }
        }
    }
}

TEST(DisplayClient, AnnouncesTheImageAndEndsWithTheFinalPixels) {
    TevListener listener;
    ASSERT_NE(listener.port(), 0);
    // Wide enough that a layer goes out in several bands of rows.
    const uint32_t w = 1000, h = 300;
    const uint32_t mask = host::aov_bit(host::Aov::Albedo) | host::aov_bit(host::Aov::Depth);
    std::vector<std::string> log;
    std::mutex log_mutex;
    DisplayClient client(config(listener.port(), w, h, mask, log, log_mutex));
    ASSERT_TRUE(listener.wait([](const auto& images) { return !images.empty() && images[0].created; }));
    // The viewer has the image; the first offer after connecting is due at once.
    while (client.updates_sent() == 0)
        ASSERT_TRUE(client.offer(pattern(w, h, mask, 1.0f)).ok());
    ASSERT_TRUE(client.finish(pattern(w, h, mask, 2.0f)).ok());
    EXPECT_GE(client.updates_sent(), 2u); // an offer at least, then the final image
    ASSERT_TRUE(listener.wait([](const auto& images) { return images[0].closed; }));
    const std::vector<TevImage> images = listener.images();
    ASSERT_EQ(images.size(), 1u);
    expect_image_is(images[0], w, h, mask, pattern(w, h, mask, 2.0f));
    EXPECT_TRUE(log.empty());
}

TEST(DisplayClient, WithoutAViewerWarnsOnceAndNeverFills) {
    std::vector<std::string> log;
    std::mutex log_mutex;
    DisplayConfig c = config(test::unused_port(), 8, 4, 0, log, log_mutex);
    DisplayClient client(std::move(c));
    int fills = 0;
    const DisplayClient::Fill counting = [&](RenderedImage& image) {
        ++fills;
        return pattern(8, 4, 0, 0.0f)(image);
    };
    // Several back-off periods of offers: none reaches the fill, none waits.
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
    while (std::chrono::steady_clock::now() < until)
        ASSERT_TRUE(client.offer(counting).ok());
    EXPECT_EQ(fills, 0);
    ASSERT_TRUE(client.finish(counting).ok()); // one last try, refused too
    EXPECT_EQ(client.updates_sent(), 0u);
    EXPECT_EQ(client.connections(), 0u);
    std::lock_guard<std::mutex> lock(log_mutex);
    ASSERT_EQ(log.size(), 1u);
    EXPECT_NE(log[0].find("warning: display server 127.0.0.1:"), std::string::npos) << log[0];
    EXPECT_NE(log[0].find(": connection refused; retrying"), std::string::npos) << log[0];
}

TEST(DisplayClient, AViewerThatClosesIsReconnectedAndGetsTheFinalImage) {
    // The first connection closes after CreateImage and one band of rows: the client is left
    // sending the other bands (24 MB in all) into a closed socket.
    TevListener listener(2);
    const uint32_t w = 2000, h = 1000;
    std::vector<std::string> log;
    std::mutex log_mutex;
    DisplayClient client(config(listener.port(), w, h, 0, log, log_mutex));
    // Sends to the closed connection fail (EPIPE, never SIGPIPE); the client connects again.
    while (client.connections() < 2)
        ASSERT_TRUE(client.offer(pattern(w, h, 0, 1.0f)).ok());
    ASSERT_TRUE(client.finish(pattern(w, h, 0, 3.0f)).ok());
    ASSERT_TRUE(listener.wait([](const auto& images) { return images.size() >= 2 && images.back().closed; }));
    const std::vector<TevImage> images = listener.images();
    expect_image_is(images.back(), w, h, 0, pattern(w, h, 0, 3.0f));
    std::lock_guard<std::mutex> lock(log_mutex);
    ASSERT_GE(log.size(), 1u);
    EXPECT_NE(log[0].find(": connection lost ("), std::string::npos) << log[0];
}

} // namespace
} // namespace kiln::app
