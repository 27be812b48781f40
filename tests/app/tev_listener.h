#pragma once
/// \file
/// A stand-in for the tev viewer in tests: decodes tev's packets (written from the layout in
/// runtime/app/tev_protocol.h, independently of Kiln's encoder) and a TCP listener on 127.0.0.1
/// that assembles the images each connection sends.

#include <poll.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

namespace kiln::test {

/// One decoded packet (the fields its type has; the others stay empty).
struct TevPacket {
    uint8_t type = 0xff;
    bool grab_focus = false;
    std::string name;
    int32_t width = 0, height = 0; ///< CreateImage: the image; UpdateImageV3: the rectangle
    int32_t x = 0, y = 0;
    std::vector<std::string> channels;
    std::vector<int64_t> offsets, strides;
    std::vector<float> values;
};

/// Reads the fields of one packet, checking every read against its end.
class TevReader {
  public:
    explicit TevReader(std::span<const uint8_t> bytes) : bytes_(bytes) {}
    bool ok() const { return ok_; }
    bool at_end() const { return at_ == bytes_.size(); }
    template <class T> T number() {
        T v{};
        if (!take(sizeof(T)))
            return v;
        std::memcpy(&v, bytes_.data() + at_ - sizeof(T), sizeof(T)); // little-endian host
        return v;
    }
    std::string string() {
        std::string s;
        while (ok_ && at_ < bytes_.size() && bytes_[at_] != 0) s += static_cast<char>(bytes_[at_++]);
        ok_ = ok_ && take(1);
        return s;
    }
    std::vector<float> floats(size_t count) {
        std::vector<float> v(count);
        if (count > (bytes_.size() - at_) / sizeof(float) || !take(count * sizeof(float)))
            ok_ = false;
        else if (count)
            std::memcpy(v.data(), bytes_.data() + at_ - count * sizeof(float), count * sizeof(float));
        return v;
    }

  private:
    bool take(size_t n) {
        ok_ = ok_ && n <= bytes_.size() - at_;
        if (ok_)
            at_ += n;
        return ok_;
    }
    std::span<const uint8_t> bytes_;
    size_t at_ = 0;
    bool ok_ = true;
};

/// Decodes one whole packet (length included); false when it is malformed or of another type
/// than CreateImage (4), UpdateImageV3 (6) or CloseImage (2).
inline bool decode_tev_packet(std::span<const uint8_t> bytes, TevPacket& out) {
    TevReader r(bytes);
    if (r.number<uint32_t>() != bytes.size())
        return false;
    out.type = r.number<uint8_t>();
    if (out.type == 2) {
        out.name = r.string();
        return r.ok() && r.at_end();
    }
    if (out.type != 4 && out.type != 6)
        return false;
    out.grab_focus = r.number<uint8_t>() == 1;
    out.name = r.string();
    if (out.type == 4) {
        out.width = r.number<int32_t>();
        out.height = r.number<int32_t>();
    }
    const int32_t n = r.number<int32_t>();
    if (!r.ok() || n < 0 || n > 1024)
        return false;
    for (int32_t c = 0; c < n; ++c) out.channels.push_back(r.string());
    if (out.type == 4)
        return r.ok() && r.at_end();
    out.x = r.number<int32_t>();
    out.y = r.number<int32_t>();
    out.width = r.number<int32_t>();
    out.height = r.number<int32_t>();
    for (int32_t c = 0; c < n; ++c) out.offsets.push_back(r.number<int64_t>());
    for (int32_t c = 0; c < n; ++c) out.strides.push_back(r.number<int64_t>());
    const int64_t pixels = int64_t{out.width} * out.height;
    int64_t count = 0;
    for (int32_t c = 0; c < n && pixels > 0; ++c)
        count = std::max(count, out.offsets[c] + (pixels - 1) * out.strides[c] + 1);
    out.values = r.floats(static_cast<size_t>(count));
    return r.ok() && r.at_end();
}

/// The image one connection built: CreateImage, then every update applied.
struct TevImage {
    bool created = false;
    std::string name;
    int32_t width = 0, height = 0;
    std::vector<std::string> channels;
    std::map<std::string, std::vector<float>> values; ///< per channel, width * height
    uint32_t updates = 0;
    std::string error; ///< a malformed packet or an update outside the image
    bool closed = false; ///< the client closed, or the listener closed it
};

/// Applies a decoded packet to `image` (tev's behaviour: updates of an unknown image are dropped).
inline void apply_tev_packet(const TevPacket& p, TevImage& image) {
    if (p.type == 4) {
        image.created = true;
        image.name = p.name;
        image.width = p.width;
        image.height = p.height;
        image.channels = p.channels;
        image.values.clear();
        for (const std::string& c : p.channels)
            image.values[c].assign(size_t(p.width) * size_t(p.height), 0.0f);
        return;
    }
    if (p.type != 6)
        return;
    if (!image.created || p.name != image.name || p.x < 0 || p.y < 0 ||
        p.x + p.width > image.width || p.y + p.height > image.height) {
        image.error = "an update outside the created image";
        return;
    }
    for (size_t c = 0; c < p.channels.size(); ++c) {
        auto it = image.values.find(p.channels[c]);
        if (it == image.values.end()) {
            image.error = "an update of channel " + p.channels[c] + ", never created";
            return;
        }
        for (int32_t py = 0; py < p.height; ++py) {
            for (int32_t px = 0; px < p.width; ++px) {
                const int64_t i = int64_t{py} * p.width + px;
                it->second[size_t(p.y + py) * size_t(image.width) + size_t(p.x + px)] =
                    p.values[size_t(p.offsets[c] + i * p.strides[c])];
            }
        }
    }
    ++image.updates;
}

/// Listens on 127.0.0.1 (a port of the system's choice) and decodes what each client sends.
class TevListener {
  public:
    /// `close_first_after`: > 0 closes the first connection after that many packets.
    explicit TevListener(int close_first_after = 0) : close_first_after_(close_first_after) {
        fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        socklen_t len = sizeof(a);
        if (fd_ < 0 || bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
            listen(fd_, 8) != 0 || getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0)
            return;
        port_ = ntohs(a.sin_port);
        thread_ = std::thread([this] { run(); });
    }
    ~TevListener() {
        stop_ = true;
        if (thread_.joinable())
            thread_.join();
        for (Conn& c : conns_)
            if (c.fd >= 0)
                close(c.fd);
        if (fd_ >= 0)
            close(fd_);
    }
    TevListener(const TevListener&) = delete;
    TevListener& operator=(const TevListener&) = delete;

    uint16_t port() const { return port_; }

    /// The images so far, one per connection.
    std::vector<TevImage> images() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return images_;
    }
    /// Waits until `done(images)`; `safety_s` only ends a test that would otherwise hang.
    bool wait(const std::function<bool(const std::vector<TevImage>&)>& done,
              double safety_s = 60.0) {
        std::unique_lock<std::mutex> lock(mutex_);
        return cv_.wait_for(lock, std::chrono::duration<double>(safety_s),
                            [&] { return done(images_); });
    }

  private:
    struct Conn {
        int fd = -1;
        std::vector<uint8_t> buffer;
        int packets = 0;
    };

    void run() {
        while (!stop_) {
            std::vector<pollfd> fds{{fd_, POLLIN, 0}};
            for (const Conn& c : conns_) fds.push_back({c.fd, POLLIN, 0});
            if (poll(fds.data(), fds.size(), 20) <= 0)
                continue;
            if (fds[0].revents & POLLIN) {
                const int c = accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
                if (c >= 0) {
                    conns_.push_back({c, {}, 0});
                    std::lock_guard<std::mutex> lock(mutex_);
                    images_.emplace_back();
                }
            }
            for (size_t i = 0; i + 1 < fds.size(); ++i)
                if (fds[i + 1].revents != 0)
                    service(i);
            cv_.notify_all();
        }
    }

    void service(size_t index) {
        Conn& c = conns_[index];
        if (c.fd < 0)
            return;
        uint8_t chunk[65536];
        const ssize_t n = recv(c.fd, chunk, sizeof(chunk), 0);
        std::lock_guard<std::mutex> lock(mutex_);
        TevImage& image = images_[index];
        if (n <= 0) {
            close(c.fd);
            c.fd = -1;
            image.closed = true;
            return;
        }
        c.buffer.insert(c.buffer.end(), chunk, chunk + n);
        while (c.buffer.size() >= 4 && c.fd >= 0) {
            uint32_t length = 0;
            std::memcpy(&length, c.buffer.data(), 4);
            if (length < 5) {
                image.error = "a packet shorter than its header";
                c.buffer.clear();
                return;
            }
            if (c.buffer.size() < length)
                return;
            TevPacket p;
            if (!decode_tev_packet(std::span<const uint8_t>(c.buffer.data(), length), p))
                image.error = "a malformed packet";
            else
                apply_tev_packet(p, image);
            c.buffer.erase(c.buffer.begin(), c.buffer.begin() + length);
            if (index == 0 && ++c.packets == close_first_after_) {
                close(c.fd); // the viewer goes away mid-render
                c.fd = -1;
                image.closed = true;
            }
        }
    }

    int close_first_after_;
    int fd_ = -1;
    uint16_t port_ = 0;
    std::vector<Conn> conns_; ///< the listener thread's own
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::vector<TevImage> images_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

/// A port with no listener: bound once by the system, then released.
inline uint16_t unused_port() {
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(a);
    bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    close(fd);
    return ntohs(a.sin_port);
}

} // namespace kiln::test
