#pragma once
/// \file
/// kiln-render --display-server: streams the render to the tev viewer (runtime/app/tev_protocol.h)
/// while it runs, from a thread of its own, so the render never waits on the network.
///
/// Double buffer: the backend's sums are the render's buffer; the client owns a second image, the
/// snapshot it sends. After a pass the render thread calls offer(): only when an update is due,
/// a viewer is connected and the sender is idle does it fill the snapshot (the normalised means,
/// what the output file would hold now) and wake the sender; otherwise it returns at once. With no
/// viewer the render thread does no work at all. The sender connects (non-blocking, with a time
/// limit), announces the image (CreateImage), sends the snapshot as UpdateImageV3 bands of rows,
/// and on a refused or lost connection warns once and tries again after 1, 2, 4, ... 30 s.
/// A viewer that closes cannot raise SIGPIPE (MSG_NOSIGNAL) or stall the render.

#include "format/status.h"
#include "runtime/app/outputs.h"
#include "runtime/app/tev_protocol.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace kiln::app {

/// What to show and how the connection behaves.
struct DisplayConfig {
    DisplayAddress address;
    std::string image_name;     ///< the image's name in tev (kiln-render: the output path)
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t aov_mask = 0;      ///< AOV layers sent besides R, G, B
    double interval_s = 2.0;    ///< least time between two updates
    double first_retry_s = 1.0; ///< wait after a failed or lost connection, doubled each time...
    double max_retry_s = 30.0;  ///< ...up to this
    double connect_timeout_s = 2.0;
    double stall_timeout_s = 5.0;  ///< a send that moves no byte this long drops the connection
    double finish_timeout_s = 10.0; ///< the most finish() waits for the last image to go out
    /// Receives each message line ("warning: display server ...: connection refused; retrying");
    /// empty: "kiln-render: " + line on stderr.
    std::function<void(const std::string&)> log;
};

/// The channels CreateImage announces: R, G, B, then each AOV of `aov_mask` as its EXR layer
/// names them (albedo.R, normal.X, depth.Z, ...), in the order updates send them.
std::vector<std::string> display_channel_names(uint32_t aov_mask);

/// The AOVs --display-aov names (`names`: empty or "all" = every AOV of `render_mask`, "none" =
/// no AOV), each of which must be rendered (in `render_mask`). Returns "" and sets `out`, or the
/// message.
std::string display_aov_mask(const std::vector<std::string>& names, uint32_t render_mask,
                             uint32_t& out);

class DisplayClient {
  public:
    /// Fills an image with the render's current means (rgb, and the AOVs of the config's mask).
    using Fill = std::function<Status(RenderedImage&)>;

    /// Starts the sender, which connects at once.
    explicit DisplayClient(DisplayConfig config);
    /// Stops the sender without waiting for anything it has not sent.
    ~DisplayClient();
    DisplayClient(const DisplayClient&) = delete;
    DisplayClient& operator=(const DisplayClient&) = delete;

    /// Render thread, after a pass: hands a snapshot over when an update is due (interval_s since
    /// the last one, or a viewer has just connected), a viewer is connected and the sender idle;
    /// else returns at once. An error is `fill`'s.
    Status offer(const Fill& fill);
    /// At the end: waits for the update in flight, hands the final snapshot over, connects once
    /// more when no viewer is connected, and waits until it is sent (at most finish_timeout_s).
    /// Then stops the sender; the image stays open in tev.
    Status finish(const Fill& fill);

    /// Updates sent whole, and connections made (for tests and messages).
    uint64_t updates_sent() const;
    uint32_t connections() const;
    /// After finish(): "display server HOST:PORT: 12 updates (88.0 MiB) over 1 connection; 0.012 s
    /// on the render thread, 0.150 s of sender CPU" (what the live view cost).
    std::string summary() const;

  private:
    using Clock = std::chrono::steady_clock;
    /// The snapshot: Idle (the sender waits for one), Filling (the render thread writes it),
    /// Ready (the sender sends it).
    enum class Snapshot { Idle, Filling, Ready };

    void run();
    /// The sender's loop, holding `lock` except while it connects or sends.
    void serve(std::unique_lock<std::mutex>& lock);
    /// Connects and sends CreateImage; false (and the reason) on failure.
    bool connect_and_announce(std::string& reason);
    /// Sends the snapshot as bands of rows, layer by layer.
    bool send_snapshot(std::string& reason);
    bool send_all(const std::vector<uint8_t>& bytes, std::string& reason);
    void disconnect();
    /// After a failure: warn once per outage, schedule the next try. Holds `mutex_`.
    void failed(const std::string& reason);
    void log(const std::string& line) const;

    DisplayConfig config_;
    std::vector<std::string> channel_names_;
    RenderedImage snapshot_;
    std::vector<uint8_t> packet_; ///< the sender's packet buffer, reused
    int fd_ = -1;                 ///< the sender's socket

    mutable std::mutex mutex_;
    std::condition_variable cv_;
    Snapshot state_ = Snapshot::Idle;
    bool connected_ = false;
    bool fresh_ = false;        ///< connected, and no update handed over yet on this connection
    bool final_ = false;        ///< the snapshot is the last one
    bool done_ = false;         ///< the last snapshot is sent or given up
    bool final_resent_ = false; ///< the last snapshot, cut off once, was handed to a new connection
    bool warned_ = false;       ///< this outage was reported
    double retry_s_ = 0.0;      ///< the next back-off
    Clock::time_point next_try_{};
    Clock::time_point last_offer_{};
    uint64_t updates_ = 0;
    uint32_t connections_ = 0;
    std::atomic<uint64_t> bytes_sent_{0};
    double fill_seconds_ = 0.0;       ///< the render thread's time in fill (its only cost)
    double sender_cpu_seconds_ = 0.0; ///< the sender thread's CPU time, set when it ends
    std::atomic<bool> stop_{false};
    std::thread sender_;
};

/// kiln-render's live view: a client for --display-server (already checked) showing `image_name`
/// with the AOVs of `aov_mask`, or null without --display-server.
std::unique_ptr<DisplayClient> start_display(const std::string& server, double interval_s,
                                             const std::string& image_name, uint32_t width,
                                             uint32_t height, uint32_t aov_mask);

} // namespace kiln::app
