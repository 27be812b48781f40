#pragma once
/// \file
/// How every Kiln tool writes an output file (a .kiln, an image, a checkpoint, a stats report).
///
/// A regular file is replaced atomically: the bytes go to a temporary file beside it, which is
/// renamed onto it (fsynced first, unless the writer asks otherwise), so a reader sees the old file or the new one and a failed write
/// leaves nothing behind. The path is resolved first: symbolic links are followed to their final
/// target (a link stays a link; a dangling link creates the file it names), and what cannot be
/// replaced by a rename -- a pipe, a character device such as /dev/null or a terminal, this
/// process's own descriptors (/dev/stdout, /dev/fd/N) -- is written directly instead, with no
/// temporary file.

#include "format/status.h"

#include <cstdint>
#include <span>
#include <string>

namespace kiln::format {

/// Where a write to an output path lands.
struct OutputTarget {
    enum class Kind {
        File,       ///< a regular file, new or existing: temporary file + rename
        Stream,     ///< a FIFO, character device or /proc file: opened and written directly
        Descriptor, ///< one of this process's descriptors (/dev/stdout, /dev/fd/N): written
                    ///< directly
    };
    Kind kind = Kind::File;
    std::string path;    ///< the final target, symbolic links followed (File, Stream)
    int descriptor = -1; ///< Descriptor only
};

/// Resolves `path` to the place a write lands. Fails, naming `path`, for a directory, a block
/// device, a socket, a symbolic-link loop, or a new file whose folder does not exist.
Status resolve_output(const std::string& path, OutputTarget& out);

/// The checks a tool makes on its output before doing any work: `output` resolves (see
/// resolve_output) and is not the same file as `input` (same inode, through any link or hard
/// link), so a mistyped `-o` can neither land in a folder nor overwrite what is being read.
Status check_output_path(const std::string& output, const std::string& input);

/// Whether committing a regular file also waits for its bytes to reach the disk.
enum class Durability {
    Synced,     ///< fsync the file before the rename and the folder after: a render, a checkpoint
    RenameOnly, ///< rename without fsync, as linkers and compilers do: a rebuildable .kiln,
                ///< whose fsync cost a fifth of a large compile; the rename is still atomic for
                ///< readers, only a power loss right after it may lose the new file's bytes
};

/// An output file written as resolve_output says: for a regular file, bytes go to a temporary
/// file beside the final target and commit() renames it onto the target (keeping an existing
/// target's permissions), fsyncing first unless opened Durability::RenameOnly; destroyed
/// uncommitted, it removes the temporary file, so a failed write leaves nothing behind. For a
/// stream or descriptor the bytes go straight out and what was written before a failure cannot
/// be taken back.
class AtomicFile {
  public:
    AtomicFile() = default;
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    Status open(const std::string& path, Durability durability = Durability::Synced);
    /// Reserves disk blocks for the `bytes` about to be written to the temporary file (Linux
    /// fallocate, FALLOC_FL_KEEP_SIZE: the size still grows only with what is written). A hint
    /// that changes no byte: ext4 then maps the pages of each write onto blocks already
    /// allocated instead of reserving delayed allocation page by page, which was half the cost of
    /// writing a 100 MB file into the page cache on the 2-core VM (0.10-0.13 s -> 0.05-0.06 s).
    /// Ignored for streams and descriptors and where the file system cannot.
    void reserve(uint64_t bytes);
    Status write(std::span<const uint8_t> bytes);
    /// Writes `count` zero bytes.
    Status write_zeros(uint64_t count);
    /// Whether write_at works: a regular file (its temporary file), not a stream or descriptor.
    bool can_write_at() const { return fd_ >= 0 && !direct_; }
    /// Overwrites bytes already written at `offset` (pwrite; the position of write() is kept):
    /// for a header whose checksums are known only once the body is written. Requires
    /// can_write_at().
    Status write_at(uint64_t offset, std::span<const uint8_t> bytes);
    Status commit();

  private:
    /// Writes all of `bytes`: at the file position when `offset` < 0 (write), else at `offset`
    /// (pwrite).
    Status write_all(std::span<const uint8_t> bytes, int64_t offset);
    Status open_temporary();
    Status fail(const char* what);
    void discard();
    std::string path_;   ///< as given, for messages
    std::string target_; ///< the final target (File)
    std::string temp_;   ///< the temporary file beside target_ (File)
    bool direct_ = false;
    Durability durability_ = Durability::Synced;
    unsigned mode_ = 0644; ///< permissions of the committed file
    int fd_ = -1;
};

/// Writes `bytes` to `path` as AtomicFile does. Used for every output Kiln writes.
Status write_file_atomically(const std::string& path, std::span<const uint8_t> bytes);

} // namespace kiln::format
