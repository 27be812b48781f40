#include "runtime/app/display_client.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <netdb.h>
#include <poll.h>
#include <span>
#include <sys/socket.h>
#include <unistd.h>

namespace kiln::app {
namespace {

/// poll() waits in slices this long so a stop request is seen quickly.
constexpr int kPollSliceMs = 100;
/// Floats per UpdateImage packet (about 1 MiB): big enough to keep the link busy, small enough
/// that tev shows a large image filling in band by band.
constexpr size_t kPacketFloats = size_t{1} << 18;

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// The calling thread's CPU seconds.
double thread_cpu_seconds() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

/// strerror in the lower case of Kiln's messages ("connection refused").
std::string error_text(int err) {
    std::string s = std::strerror(err);
    if (!s.empty() && s[0] >= 'A' && s[0] <= 'Z')
        s[0] = static_cast<char>(s[0] - 'A' + 'a');
    return s;
}

/// Waits until `fd` is ready for `events`, in slices that watch `stop`; false on timeout or stop.
bool wait_ready(int fd, short events, double timeout_s, const std::atomic<bool>& stop) {
    for (double waited = 0.0; waited < timeout_s && !stop; waited += kPollSliceMs / 1000.0) {
        pollfd p{fd, events, 0};
        const int r = poll(&p, 1, kPollSliceMs);
        if (r > 0)
            return true;
        if (r < 0 && errno != EINTR)
            return false;
    }
    return false;
}

/// A non-blocking connect to one address, bounded by `timeout_s`; the socket or -1 and `err`.
int connect_one(const addrinfo& a, double timeout_s, const std::atomic<bool>& stop, int& err) {
    const int fd = socket(a.ai_family, a.ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a.ai_protocol);
    if (fd < 0) {
        err = errno;
        return -1;
    }
    if (connect(fd, a.ai_addr, a.ai_addrlen) == 0)
        return fd;
    err = errno;
    if (err == EINPROGRESS) {
        err = ETIMEDOUT;
        if (wait_ready(fd, POLLOUT, timeout_s, stop)) {
            socklen_t len = sizeof(err);
            if (getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) != 0)
                err = errno;
            if (err == 0)
                return fd;
        }
    }
    close(fd);
    return -1;
}

/// True when the viewer has closed its end (tev never sends anything, so readable means EOF). The
/// first send() after a close usually succeeds into the socket buffer and is lost, so the sender
/// asks before each snapshot instead of learning it one update too late.
bool peer_closed(int fd) {
    pollfd p{fd, POLLIN | POLLRDHUP, 0};
    if (poll(&p, 1, 0) <= 0)
        return false;
    if (p.revents & (POLLHUP | POLLERR | POLLRDHUP))
        return true;
    char byte = 0;
    return recv(fd, &byte, 1, MSG_PEEK | MSG_DONTWAIT) == 0;
}

/// Where each channel of a layer lies in its buffer: interleaved, `count` floats per pixel.
std::vector<TevChannel> layer_channels(std::span<const std::string> names, size_t first,
                                       uint32_t count) {
    std::vector<TevChannel> out;
    for (uint32_t c = 0; c < count; ++c)
        out.push_back({names[first + c], static_cast<int64_t>(c), static_cast<int64_t>(count)});
    return out;
}

} // namespace

std::vector<std::string> display_channel_names(uint32_t aov_mask) {
    std::vector<std::string> names = {"R", "G", "B"};
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if ((aov_mask & (1u << i)) == 0)
            continue;
        const host::AovDesc& d = host::kAovDescs[i];
        for (uint32_t c = 0; c < d.channels; ++c)
            names.push_back(std::string(d.name) + "." + d.channel_names[c]);
    }
    return names;
}

std::string display_aov_mask(const std::vector<std::string>& names, uint32_t render_mask,
                             uint32_t& out) {
    out = names.empty() ? render_mask : 0;
    for (const std::string& name : names) {
        host::Aov aov;
        if (name == "none" && names.size() == 1)
            return {};
        if (name == "all") {
            out |= render_mask;
            continue;
        }
        if (!host::aov_from_name(name, aov))
            return "unknown AOV '" + name + "' (names given to --aov, all, or none alone)";
        if ((render_mask & host::aov_bit(aov)) == 0)
            return "'" + name + "' is not rendered; add it to --aov";
        out |= host::aov_bit(aov);
    }
    return {};
}

std::unique_ptr<DisplayClient> start_display(const std::string& server, double interval_s,
                                             const std::string& image_name, uint32_t width,
                                             uint32_t height, uint32_t aov_mask) {
    if (server.empty())
        return nullptr;
    DisplayConfig config;
    parse_display_address(server, config.address); // checked by the command line
    config.interval_s = interval_s;
    config.image_name = image_name;
    config.width = width;
    config.height = height;
    config.aov_mask = aov_mask;
    return std::make_unique<DisplayClient>(std::move(config));
}

DisplayClient::DisplayClient(DisplayConfig config)
    : config_(std::move(config)), channel_names_(display_channel_names(config_.aov_mask)),
      retry_s_(config_.first_retry_s) {
    sender_ = std::thread([this] { run(); });
}

DisplayClient::~DisplayClient() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    cv_.notify_all();
    if (sender_.joinable())
        sender_.join();
    disconnect();
}

uint64_t DisplayClient::updates_sent() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return updates_;
}

uint32_t DisplayClient::connections() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return connections_;
}

std::string DisplayClient::summary() const {
    std::lock_guard<std::mutex> lock(mutex_);
    char text[256];
    std::snprintf(text, sizeof(text),
                  "%llu update%s (%.1f MiB) over %u connection%s; %.3f s on the render thread, "
                  "%.3f s of sender CPU",
                  static_cast<unsigned long long>(updates_), updates_ == 1 ? "" : "s",
                  static_cast<double>(bytes_sent_.load()) / (1024.0 * 1024.0), connections_,
                  connections_ == 1 ? "" : "s", fill_seconds_, sender_cpu_seconds_);
    return "display server " + config_.address.text() + ": " + text;
}

void DisplayClient::log(const std::string& line) const {
    if (config_.log)
        config_.log(line);
    else
        std::fprintf(stderr, "kiln-render: %s\n", line.c_str());
}

Status DisplayClient::offer(const Fill& fill) {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!connected_ || state_ != Snapshot::Idle || stop_)
            return Status::success();
        const double since = std::chrono::duration<double>(Clock::now() - last_offer_).count();
        if (!fresh_ && since < config_.interval_s)
            return Status::success();
        state_ = Snapshot::Filling; // the sender leaves the snapshot alone until Ready
    }
    const Clock::time_point t0 = Clock::now();
    const Status s = fill(snapshot_);
    fill_seconds_ += seconds_since(t0);
    {
        std::lock_guard<std::mutex> lock(mutex_);
        state_ = s.ok() ? Snapshot::Ready : Snapshot::Idle;
        fresh_ = false;
        last_offer_ = Clock::now();
    }
    cv_.notify_all();
    return s;
}

Status DisplayClient::finish(const Fill& fill) {
    const Clock::time_point deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(config_.finish_timeout_s));
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_until(lock, deadline, [&] { return state_ == Snapshot::Idle; }))
        return Status::success(); // the viewer is too slow; the outputs are written already
    state_ = Snapshot::Filling;
    lock.unlock();
    const Clock::time_point t0 = Clock::now();
    const Status s = fill(snapshot_);
    fill_seconds_ += seconds_since(t0);
    lock.lock();
    if (!s.ok()) {
        state_ = Snapshot::Idle;
        return s;
    }
    state_ = Snapshot::Ready;
    final_ = true;
    cv_.notify_all();
    cv_.wait_until(lock, deadline, [&] { return done_; });
    stop_ = true;
    lock.unlock();
    cv_.notify_all();
    sender_.join();
    disconnect(); // the viewer keeps the image; the connection ends with the render
    return Status::success();
}

void DisplayClient::failed(const std::string& reason) {
    if (!warned_) {
        log("warning: display server " + config_.address.text() + ": " + reason + "; retrying");
        warned_ = true;
    }
    next_try_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(retry_s_));
    retry_s_ = std::min(retry_s_ * 2.0, config_.max_retry_s);
}

void DisplayClient::run() {
    std::unique_lock<std::mutex> lock(mutex_);
    serve(lock);
    sender_cpu_seconds_ = thread_cpu_seconds();
}

void DisplayClient::serve(std::unique_lock<std::mutex>& lock) {
    while (!stop_) {
        if (!connected_) {
            // The final snapshot gets one more try at once, whatever the back-off says.
            if (!final_ && Clock::now() < next_try_) {
                cv_.wait_until(lock, next_try_, [&] { return stop_ || final_; });
                continue;
            }
            const bool last_try = final_;
            lock.unlock();
            std::string reason;
            const bool ok = connect_and_announce(reason);
            lock.lock();
            if (ok) {
                if (warned_)
                    log("display server " + config_.address.text() + ": connected");
                connected_ = fresh_ = true;
                warned_ = false;
                retry_s_ = config_.first_retry_s;
                ++connections_;
            } else if (!stop_) {
                failed(reason);
                if (last_try) {
                    done_ = true;
                    cv_.notify_all();
                    cv_.wait(lock, [&] { return stop_.load(); });
                }
            }
            continue;
        }
        cv_.wait(lock, [&] { return stop_ || state_ == Snapshot::Ready; });
        if (stop_)
            break;
        lock.unlock();
        std::string reason;
        const bool ok = send_snapshot(reason);
        lock.lock();
        state_ = Snapshot::Idle;
        if (ok) {
            ++updates_;
        } else {
            disconnect();
            connected_ = false;
            if (!stop_)
                failed("connection lost (" + reason + ")");
        }
        if (final_ && (ok || stop_ || final_resent_)) {
            done_ = true;
        } else if (final_) {
            // The final snapshot was cut off: one reconnection may still deliver it.
            final_resent_ = true;
            state_ = Snapshot::Ready;
        }
        cv_.notify_all();
    }
}

bool DisplayClient::connect_and_announce(std::string& reason) {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    if (const int e = getaddrinfo(config_.address.host.c_str(), config_.address.port.c_str(),
                                  &hints, &found);
        e != 0) {
        reason = std::string("cannot resolve the host (") + gai_strerror(e) + ")";
        return false;
    }
    int err = ECONNREFUSED;
    for (const addrinfo* a = found; a != nullptr && fd_ < 0 && !stop_; a = a->ai_next)
        fd_ = connect_one(*a, config_.connect_timeout_s, stop_, err);
    freeaddrinfo(found);
    if (fd_ < 0) {
        reason = error_text(err);
        return false;
    }
    const std::vector<uint8_t> create = tev_create_image(
        config_.image_name, true, config_.width, config_.height, channel_names_);
    if (!send_all(create, reason)) {
        disconnect();
        reason = "connection lost (" + reason + ")";
        return false;
    }
    return true;
}

bool DisplayClient::send_snapshot(std::string& reason) {
    if (peer_closed(fd_)) {
        reason = "the viewer closed the connection";
        return false;
    }
    const size_t pixels_per_row = config_.width;
    size_t first_name = 0;
    // Layer 0 is the radiance, then the AOVs of the mask in order (display_channel_names).
    for (int layer = -1; layer < static_cast<int>(host::kAovCount); ++layer) {
        const bool rgb = layer < 0;
        if (!rgb && (config_.aov_mask & (1u << layer)) == 0)
            continue;
        const uint32_t count = rgb ? 3u : host::kAovDescs[layer].channels;
        const std::vector<float>& values = rgb ? snapshot_.rgb : snapshot_.aovs[layer];
        if (values.size() != pixels_per_row * config_.height * count) {
            reason = "internal: the snapshot of a layer has the wrong size";
            return false;
        }
        const std::vector<TevChannel> channels = layer_channels(channel_names_, first_name, count);
        first_name += count;
        const uint32_t rows = static_cast<uint32_t>(std::clamp<size_t>(
            kPacketFloats / std::max<size_t>(1, pixels_per_row * count), 1, config_.height));
        for (uint32_t y = 0; y < config_.height; y += rows) {
            const uint32_t h = std::min(rows, config_.height - y);
            const std::span<const float> band(values.data() + size_t{y} * pixels_per_row * count,
                                              size_t{h} * pixels_per_row * count);
            tev_update_image(config_.image_name, channels, 0, y, config_.width, h, band, packet_);
            if (!send_all(packet_, reason))
                return false;
        }
    }
    return true;
}

bool DisplayClient::send_all(const std::vector<uint8_t>& bytes, std::string& reason) {
    size_t sent = 0;
    while (sent < bytes.size()) {
        if (stop_) {
            reason = "stopped";
            return false;
        }
        // MSG_NOSIGNAL: a viewer that has gone gives EPIPE here, never SIGPIPE to the process.
        const ssize_t n = send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
        if (n > 0) {
            sent += static_cast<size_t>(n);
            bytes_sent_ += static_cast<uint64_t>(n);
            continue;
        }
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            if (!wait_ready(fd_, POLLOUT, config_.stall_timeout_s, stop_)) {
                reason = stop_ ? "stopped" : "the viewer stopped reading";
                return false;
            }
            continue;
        }
        reason = error_text(n < 0 ? errno : EPIPE);
        return false;
    }
    return true;
}

void DisplayClient::disconnect() {
    if (fd_ >= 0)
        close(fd_);
    fd_ = -1;
}

} // namespace kiln::app
