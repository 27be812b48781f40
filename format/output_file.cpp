#include "format/output_file.h"

#include <cerrno>
#include <charconv>
#include <climits>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <sys/stat.h>
#include <unistd.h>

namespace kiln::format {

namespace {

namespace fs = std::filesystem;

/// Linux's own limit on a chain of symbolic links (MAXSYMLINKS); a longer chain is a loop.
constexpr int kMaxLinkHops = 40;

Status path_error(const std::string& path, const std::string& what) {
    return Status::error(path + ": " + what);
}

bool starts_with(const std::string& text, const std::string& prefix) {
    return text.compare(0, prefix.size(), prefix) == 0;
}

/// This process's descriptor N when `path` names it (/dev/fd/N, /proc/self/fd/N,
/// /proc/<our pid>/fd/N); -1 otherwise. /dev/stdout and /dev/stderr are links to such paths.
int own_descriptor(const std::string& path) {
    const std::string prefixes[] = {"/dev/fd/", "/proc/self/fd/", "/proc/thread-self/fd/",
                                    "/proc/" + std::to_string(::getpid()) + "/fd/"};
    for (const std::string& prefix : prefixes) {
        if (path.size() <= prefix.size() || !starts_with(path, prefix))
            continue;
        int fd = -1;
        const char* last = path.data() + path.size();
        const auto [end, ec] = std::from_chars(path.data() + prefix.size(), last, fd);
        if (ec == std::errc() && end == last)
            return fd;
    }
    return -1;
}

fs::path folder_of(const std::string& path) {
    const fs::path p(path);
    return p.has_parent_path() ? p.parent_path() : fs::path(".");
}

/// Follows symbolic links from `path` to the final target. Stops at one of this process's
/// descriptors, and at any other /proc link: its text ("pipe:[1234]") is no path, the kernel
/// resolves it only when it is opened.
Status follow_links(const std::string& path, OutputTarget& out) {
    std::string current = path;
    for (int hop = 0; hop <= kMaxLinkHops; ++hop) {
        if (const int fd = own_descriptor(current); fd >= 0) {
            out.kind = OutputTarget::Kind::Descriptor;
            out.descriptor = fd;
            return Status::success();
        }
        struct stat st {};
        if (starts_with(current, "/proc/") || ::lstat(current.c_str(), &st) != 0 ||
            !S_ISLNK(st.st_mode)) {
            out.path = current;
            return Status::success();
        }
        char text[PATH_MAX];
        const ssize_t n = ::readlink(current.c_str(), text, sizeof(text) - 1);
        if (n < 0)
            return path_error(path, std::string("cannot read the link: ") + std::strerror(errno));
        const fs::path next(std::string(text, static_cast<size_t>(n)));
        // A relative link is relative to the folder holding the link.
        current =
            next.is_absolute() ? next.string() : (fs::path(current).parent_path() / next).string();
    }
    return path_error(path, "too many levels of symbolic links");
}

/// Says how to write the (link-free) target `out.path`; `name` is the path as given.
Status classify_target(const std::string& name, OutputTarget& out) {
    const std::string shown = name == out.path ? name : name + " (-> " + out.path + ")";
    struct stat st {};
    if (::stat(out.path.c_str(), &st) != 0) {
        if (errno != ENOENT)
            return path_error(shown, std::string("cannot write: ") + std::strerror(errno));
        out.kind = OutputTarget::Kind::File; // a new file
    } else if (S_ISREG(st.st_mode)) {
        out.kind = OutputTarget::Kind::File;
    } else if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || starts_with(out.path, "/proc/")) {
        out.kind = OutputTarget::Kind::Stream;
        return Status::success();
    } else if (S_ISDIR(st.st_mode)) {
        return path_error(shown, "is a directory; name the output file, not its folder");
    } else if (S_ISBLK(st.st_mode)) {
        return path_error(shown, "is a block device; refusing to write over it");
    } else {
        return path_error(shown, "is a socket or other special file; cannot write a file there");
    }
    // A regular file, new or replaced, needs its folder: the temporary file is made there.
    const fs::path folder = folder_of(out.path);
    std::error_code ec;
    if (!fs::is_directory(folder, ec))
        return path_error(shown, "the folder " + folder.string() + " does not exist");
    if (::access(folder.c_str(), W_OK) != 0) {
        return path_error(shown, "cannot write in the folder " + folder.string() + ": " +
                                     std::strerror(errno));
    }
    return Status::success();
}

} // namespace

Status resolve_output(const std::string& path, OutputTarget& out) {
    out = OutputTarget{};
    if (path.empty())
        return Status::error("empty output path");
    KILN_TRY(follow_links(path, out));
    if (out.kind == OutputTarget::Kind::Descriptor)
        return Status::success();
    return classify_target(path, out);
}

Status check_output_path(const std::string& output, const std::string& input) {
    OutputTarget target;
    KILN_TRY(resolve_output(output, target));
    std::error_code ec; // false, no error, when either file does not exist
    if (!input.empty() && fs::equivalent(output, input, ec)) {
        return path_error(output,
                          "is the input file " + input + "; writing it would destroy the input");
    }
    return Status::success();
}

AtomicFile::~AtomicFile() {
    discard();
}

void AtomicFile::discard() {
    if (fd_ < 0)
        return;
    ::close(fd_);
    fd_ = -1;
    if (!direct_)
        ::unlink(temp_.c_str());
}

Status AtomicFile::fail(const char* what) {
    const int err = errno;
    discard();
    return Status::error(path_ + ": " + what + ": " + std::strerror(err));
}

namespace {

/// Puts the file `temp` in place of an existing regular file `target` by exchanging the two names
/// (renameat2 RENAME_EXCHANGE: as atomic for readers as rename) and then removing the old file
/// under the temporary name. False, with nothing changed, where there is no such target or the
/// file system cannot exchange names: the caller renames instead.
///
/// Why: renaming a new file over an existing one makes ext4 (its default auto_da_alloc) start
/// writing the new file to disk inside rename(). That took 0.05-0.2 s for an 89 MiB .kiln on the
/// 2-core VM, and the exchange 0.006 s. A render or checkpoint (Durability::Synced) is fsynced
/// before its rename anyway.
bool exchange_into_place(const std::string& temp, const std::string& target) {
#ifdef RENAME_EXCHANGE
    struct stat st {};
    if (::lstat(target.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
        return false;
    if (::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) != 0)
        return false;
    if (::unlink(temp.c_str()) == 0 || errno == ENOENT)
        return true;
    // The target changed into something unlink cannot remove (a folder) after the check: swap
    // back and let rename report it.
    (void)::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE);
    return false;
#else
    (void)temp;
    (void)target;
    return false;
#endif
}

} // namespace

Status AtomicFile::open(const std::string& path, Durability durability) {
    discard();
    path_ = path;
    durability_ = durability;
    OutputTarget target;
    KILN_TRY(resolve_output(path, target));
    direct_ = target.kind != OutputTarget::Kind::File;
    switch (target.kind) {
    case OutputTarget::Kind::Descriptor:
        std::fflush(nullptr); // what the tool printed to stdout/stderr comes first
        fd_ = ::fcntl(target.descriptor, F_DUPFD_CLOEXEC, 0);
        if (fd_ < 0)
            return fail("descriptor not open");
        return Status::success();
    case OutputTarget::Kind::Stream:
        fd_ = ::open(target.path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
        if (fd_ < 0)
            return fail("cannot open");
        return Status::success();
    case OutputTarget::Kind::File:
        break;
    }
    target_ = target.path;
    struct stat st {};
    mode_ = ::stat(target_.c_str(), &st) == 0 ? st.st_mode & 07777 : 0644; // keep a replaced file's
    return open_temporary();
}

Status AtomicFile::open_temporary() {
    const fs::path target(target_);
    std::string name = "."; // built in steps: GCC 12 warns (-Wrestrict) on "." + std::string
    name += target.filename().string();
    name += ".tmp-XXXXXX";
    temp_ = (target.parent_path() / name).string();
    fd_ = ::mkstemp(temp_.data());
    if (fd_ < 0) {
        return Status::error(path_ + ": cannot create a temporary file in " +
                             folder_of(target_).string() + ": " + std::strerror(errno));
    }
    return Status::success();
}

void AtomicFile::reserve(uint64_t bytes) {
#ifdef __linux__
    if (fd_ >= 0 && !direct_ && bytes > 0)
        (void)::fallocate(fd_, FALLOC_FL_KEEP_SIZE, 0, static_cast<off_t>(bytes)); // a hint: failure changes nothing
#else
    (void)bytes;
#endif
}

Status AtomicFile::write(std::span<const uint8_t> bytes) { return write_all(bytes, -1); }

Status AtomicFile::write_at(uint64_t offset, std::span<const uint8_t> bytes) {
    if (!can_write_at()) return Status::error(path_ + ": cannot rewrite bytes of a stream");
    return write_all(bytes, static_cast<int64_t>(offset));
}

Status AtomicFile::write_all(std::span<const uint8_t> bytes, int64_t offset) {
    const uint8_t* data = bytes.data();
    size_t size = bytes.size();
    while (size > 0) {
        const ssize_t n = offset < 0 ? ::write(fd_, data, size) : ::pwrite(fd_, data, size, static_cast<off_t>(offset));
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return fail("write failed");
        }
        data += n;
        size -= static_cast<size_t>(n);
        if (offset >= 0) offset += n;
    }
    return Status::success();
}

Status AtomicFile::write_zeros(uint64_t count) {
    static const uint8_t kZeros[4096] = {};
    while (count > 0) {
        const uint64_t n = count < sizeof(kZeros) ? count : sizeof(kZeros);
        KILN_TRY(write({kZeros, n}));
        count -= n;
    }
    return Status::success();
}

Status AtomicFile::commit() {
    if (direct_) { // nothing to sync or rename on a pipe, device or borrowed descriptor
        const int fd = fd_;
        fd_ = -1;
        if (::close(fd) != 0)
            return Status::error(path_ + ": close failed: " + std::strerror(errno));
        return Status::success();
    }
    const bool synced = durability_ == Durability::Synced;
    if (synced && ::fsync(fd_) != 0)
        return fail("fsync failed");
    if (::fchmod(fd_, static_cast<mode_t>(mode_)) != 0)
        return fail("chmod failed");
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) {
        const int err = errno;
        ::unlink(temp_.c_str());
        return Status::error(path_ + ": close failed: " + std::strerror(err));
    }
    if (!synced && exchange_into_place(temp_, target_))
        return Status::success();
    if (::rename(temp_.c_str(), target_.c_str()) != 0) {
        const int err = errno;
        ::unlink(temp_.c_str());
        return Status::error(path_ + ": rename failed: " + std::strerror(err));
    }
    // Make the rename durable.
    const int dfd = synced ? ::open(folder_of(target_).c_str(), O_RDONLY | O_DIRECTORY) : -1;
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
    return Status::success();
}

Status write_file_atomically(const std::string& path, std::span<const uint8_t> bytes) {
    AtomicFile f;
    KILN_TRY(f.open(path));
    KILN_TRY(f.write(bytes));
    return f.commit();
}

} // namespace kiln::format
