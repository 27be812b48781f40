#include "runtime/image/atomic_file.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <unistd.h>

namespace kiln::image {
namespace {

Status os_error(const std::string& path, const char* what) {
    return Status::error(path + ": " + what + ": " + std::strerror(errno));
}

} // namespace

Status write_file_atomic(const std::string& path, std::span<const uint8_t> bytes) {
    const std::filesystem::path target(path);
    std::filesystem::path dir = target.parent_path();
    if (dir.empty()) dir = ".";
    std::string temp = (dir / ("." + target.filename().string() + ".tmp.XXXXXX")).string();
    const int fd = mkstemp(temp.data());
    if (fd < 0) return os_error(path, "cannot create a temporary file in its directory");
    size_t written = 0;
    while (written < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
        if (n < 0) {
            if (errno == EINTR) continue;
            Status s = os_error(path, "write failed");
            ::close(fd);
            ::unlink(temp.c_str());
            return s;
        }
        written += static_cast<size_t>(n);
    }
    // mkstemp creates 0600; give the image the usual permissions (0666 less the umask).
    const mode_t mask = ::umask(0);
    ::umask(mask);
    if (::fchmod(fd, 0666 & ~mask) != 0 || ::fsync(fd) != 0) {
        Status s = os_error(path, "fsync failed");
        ::close(fd);
        ::unlink(temp.c_str());
        return s;
    }
    if (::close(fd) != 0) {
        Status s = os_error(path, "close failed");
        ::unlink(temp.c_str());
        return s;
    }
    if (::rename(temp.c_str(), path.c_str()) != 0) {
        Status s = os_error(path, "rename failed");
        ::unlink(temp.c_str());
        return s;
    }
    // Make the rename itself durable.
    const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (dir_fd >= 0) {
        ::fsync(dir_fd);
        ::close(dir_fd);
    }
    return Status::success();
}

} // namespace kiln::image
