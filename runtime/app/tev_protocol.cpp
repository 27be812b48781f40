#include "runtime/app/tev_protocol.h"

#include <algorithm>
#include <bit>
#include <cstring>

namespace kiln::app {
namespace {

// tev reads floats and integers in the host's order and swaps integers only on a big-endian host;
// Kiln's targets (x86-64, AArch64) are little-endian, so floats go out as they are in memory.
static_assert(std::endian::native == std::endian::little, "tev packets are little-endian");

/// Appends fields to a packet whose first 4 bytes are its length, filled in by finish().
class PacketWriter {
  public:
    PacketWriter(std::vector<uint8_t>& out, TevPacketType type) : out_(out) {
        out_.clear();
        integer<uint32_t>(0); // the length, once known
        out_.push_back(static_cast<uint8_t>(type));
    }
    template <class T> void integer(T value) {
        for (size_t i = 0; i < sizeof(T); ++i)
            out_.push_back(static_cast<uint8_t>(static_cast<uint64_t>(value) >> (8 * i)));
    }
    void boolean(bool value) { out_.push_back(value ? 1 : 0); }
    void string(std::string_view text) {
        out_.insert(out_.end(), text.begin(), text.end());
        out_.push_back(0);
    }
    void floats(std::span<const float> values) {
        const size_t at = out_.size();
        out_.resize(at + values.size_bytes());
        if (!values.empty())
            std::memcpy(out_.data() + at, values.data(), values.size_bytes());
    }
    void finish() {
        const uint32_t length = static_cast<uint32_t>(out_.size());
        for (size_t i = 0; i < 4; ++i) out_[i] = static_cast<uint8_t>(length >> (8 * i));
    }

  private:
    std::vector<uint8_t>& out_;
};

} // namespace

std::vector<uint8_t> tev_create_image(std::string_view name, bool grab_focus, uint32_t width,
                                      uint32_t height, std::span<const std::string> channels) {
    std::vector<uint8_t> out;
    PacketWriter w(out, TevPacketType::CreateImage);
    w.boolean(grab_focus);
    w.string(name);
    w.integer<int32_t>(static_cast<int32_t>(width));
    w.integer<int32_t>(static_cast<int32_t>(height));
    w.integer<int32_t>(static_cast<int32_t>(channels.size()));
    for (const std::string& c : channels) w.string(c);
    w.finish();
    return out;
}

size_t tev_update_float_count(std::span<const TevChannel> channels, uint64_t pixels) {
    size_t count = 0;
    if (pixels == 0)
        return 0;
    for (const TevChannel& c : channels) {
        count = std::max<size_t>(count, static_cast<size_t>(c.offset) +
                                            static_cast<size_t>(pixels - 1) *
                                                static_cast<size_t>(c.stride) +
                                            1);
    }
    return count;
}

void tev_update_image(std::string_view name, std::span<const TevChannel> channels, uint32_t x,
                      uint32_t y, uint32_t width, uint32_t height, std::span<const float> values,
                      std::vector<uint8_t>& out) {
    PacketWriter w(out, TevPacketType::UpdateImageV3);
    w.boolean(false); // updates never steal the viewer's focus; CreateImage selects the image
    w.string(name);
    w.integer<int32_t>(static_cast<int32_t>(channels.size()));
    for (const TevChannel& c : channels) w.string(c.name);
    for (uint32_t v : {x, y, width, height}) w.integer<int32_t>(static_cast<int32_t>(v));
    for (const TevChannel& c : channels) w.integer<int64_t>(c.offset);
    for (const TevChannel& c : channels) w.integer<int64_t>(c.stride);
    w.floats(values);
    w.finish();
}

std::vector<uint8_t> tev_close_image(std::string_view name) {
    std::vector<uint8_t> out;
    PacketWriter w(out, TevPacketType::CloseImage);
    w.string(name);
    w.finish();
    return out;
}

std::string DisplayAddress::text() const {
    const bool v6 = host.find(':') != std::string::npos;
    return (v6 ? "[" + host + "]" : host) + ":" + port;
}

std::string parse_display_address(std::string_view text, DisplayAddress& out) {
    const std::string expected = "expected HOST:PORT (e.g. localhost:14158; [::1]:14158 for an "
                                 "IPv6 address; HOST alone means port 14158), got '" +
                                 std::string(text) + "'";
    std::string_view host = text, port;
    if (text.starts_with('[')) {
        const size_t close = text.find(']');
        if (close == std::string_view::npos)
            return "no ']' after the IPv6 address: " + expected;
        host = text.substr(1, close - 1);
        const std::string_view rest = text.substr(close + 1);
        if (!rest.empty() && !rest.starts_with(':'))
            return "text after ']' that is not ':PORT': " + expected;
        port = rest.empty() ? rest : rest.substr(1);
        if (!rest.empty() && port.empty())
            return "no port after ':': " + expected;
    } else if (const size_t colon = text.find(':'); colon != std::string_view::npos) {
        if (text.find(':', colon + 1) != std::string_view::npos)
            return "an IPv6 address goes in brackets: " + expected;
        host = text.substr(0, colon);
        port = text.substr(colon + 1);
        if (port.empty())
            return "no port after ':': " + expected;
    }
    if (host.empty())
        return "no host: " + expected;
    if (host.find_first_of(" \t\r\n") != std::string_view::npos)
        return "spaces in the host: " + expected;
    uint32_t number = port.empty() ? kTevDefaultPort : 0;
    if (!port.empty()) {
        if (port.size() > 5 || !std::all_of(port.begin(), port.end(),
                                            [](char c) { return c >= '0' && c <= '9'; }))
            return "the port must be a number from 1 to 65535: " + expected;
        for (char c : port) number = number * 10 + static_cast<uint32_t>(c - '0');
        if (number == 0 || number > 65535)
            return "the port must be a number from 1 to 65535: " + expected;
    }
    out.host = std::string(host);
    out.port = std::to_string(number);
    return {};
}

} // namespace kiln::app
