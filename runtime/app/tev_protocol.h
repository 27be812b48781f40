#pragma once
/// \file
/// The packets of the tev image viewer's TCP protocol (tev's src/Ipc.cpp; pbrt-v4's
/// --display-server speaks the same), as kiln-render --display-server sends them.
///
/// Every packet: a uint32 length that counts the whole packet (these 4 bytes included), a one-byte
/// packet type, then the payload. Integers are little-endian, a bool is one byte (0 or 1), a
/// string is its bytes and a NUL. The payloads Kiln sends:
/// - CreateImage (4): bool grab_focus, string name, int32 width, int32 height, int32 channel count,
///   one string per channel name. An image of that name already open is replaced.
/// - UpdateImageV3 (6): bool grab_focus, string name, int32 channel count, the channel names,
///   int32 x, y, width, height of the rectangle, int64 offset per channel, int64 stride per
///   channel, then floats: channel c of the rectangle's pixel p (row-major) is float
///   offset[c] + p * stride[c]; the float count is the largest offset[c] + (pixels - 1) *
///   stride[c] + 1.
/// - CloseImage (2): string name.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kiln::app {

/// tev's default port (it listens on 127.0.0.1:14158).
inline constexpr uint16_t kTevDefaultPort = 14158;

/// tev's packet types (IpcPacket::EType); Kiln sends CreateImage, UpdateImageV3 and CloseImage.
enum class TevPacketType : uint8_t {
    OpenImage = 0,
    ReloadImage = 1,
    CloseImage = 2,
    UpdateImage = 3,
    CreateImage = 4,
    UpdateImageV2 = 5,
    UpdateImageV3 = 6,
    OpenImageV2 = 7,
};

/// One channel of an UpdateImageV3 rectangle: its name and where its values lie in the floats.
struct TevChannel {
    std::string name;
    int64_t offset = 0;
    int64_t stride = 1;
};

/// A CreateImage packet.
std::vector<uint8_t> tev_create_image(std::string_view name, bool grab_focus, uint32_t width,
                                      uint32_t height, std::span<const std::string> channels);

/// Writes an UpdateImageV3 packet of the rectangle (x, y, width, height) into `out` (its storage is
/// reused from one call to the next). `values` must hold exactly the floats the header says.
void tev_update_image(std::string_view name, std::span<const TevChannel> channels, uint32_t x,
                      uint32_t y, uint32_t width, uint32_t height, std::span<const float> values,
                      std::vector<uint8_t>& out);

/// A CloseImage packet.
std::vector<uint8_t> tev_close_image(std::string_view name);

/// Floats an UpdateImageV3 of `pixels` pixels needs for these channels (0 when pixels is 0).
size_t tev_update_float_count(std::span<const TevChannel> channels, uint64_t pixels);

/// Where --display-server points: a host name or address and a port, both as getaddrinfo takes
/// them.
struct DisplayAddress {
    std::string host;
    std::string port;
    /// "host:port" ("[::1]:14158" for an IPv6 address), for messages.
    std::string text() const;
};

/// Parses "HOST:PORT", "HOST" (tev's port 14158), "[IPV6]:PORT" or "[IPV6]". Returns "" and fills
/// `out`, or what is wrong (the command line makes it exit status 2).
std::string parse_display_address(std::string_view text, DisplayAddress& out);

} // namespace kiln::app
