/// format/output_file.h: an output is written through symbolic links (the link stays, its target
/// changes), pipes, character devices and this process's descriptors are written directly (never
/// renamed over), and folders, loops and the input file itself are refused.

#include "format/output_file.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace kiln::test {
namespace {

namespace fs = std::filesystem;
using format::OutputTarget;

std::string read_text(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void write_text(const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
}

Status write_text_atomically(const fs::path& p, const std::string& text) {
    return format::write_file_atomically(
        p.string(), {reinterpret_cast<const uint8_t*>(text.data()), text.size()});
}

/// Names in `dir` (a leftover temporary file shows up here).
size_t entry_count(const fs::path& dir) {
    return static_cast<size_t>(
        std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(OutputFile, WritesThroughASymlinkAndKeepsTheLink) {
    const fs::path dir = temp_dir("output-link");
    write_text(dir / "real.png", "old");
    fs::create_symlink("real.png", dir / "link.png");
    ASSERT_TRUE(write_text_atomically(dir / "link.png", "new").ok());
    EXPECT_TRUE(fs::is_symlink(dir / "link.png"));
    EXPECT_EQ(fs::read_symlink(dir / "link.png"), "real.png");
    EXPECT_EQ(read_text(dir / "real.png"), "new");
    EXPECT_EQ(entry_count(dir), 2u);
}

TEST(OutputFile, FollowsARelativeChainAndPutsTheTemporaryBesideTheTarget) {
    const fs::path dir = temp_dir("output-chain");
    fs::create_directories(dir / "a");
    fs::create_directories(dir / "b");
    write_text(dir / "b" / "real.kiln", "old");
    fs::create_symlink("../b/real.kiln", dir / "a" / "hop.kiln"); // relative to a/
    fs::create_symlink("a/hop.kiln", dir / "first.kiln");
    format::OutputTarget target;
    ASSERT_TRUE(format::resolve_output((dir / "first.kiln").string(), target).ok());
    EXPECT_EQ(target.kind, OutputTarget::Kind::File);
    EXPECT_TRUE(fs::equivalent(target.path, dir / "b" / "real.kiln")) << target.path;
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "first.kiln").string()).ok());
        EXPECT_EQ(entry_count(dir / "b"), 2u); // real.kiln and the temporary, beside the target
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>("new"), 3}).ok());
        ASSERT_TRUE(f.commit().ok());
    }
    EXPECT_EQ(read_text(dir / "b" / "real.kiln"), "new");
    EXPECT_TRUE(fs::is_symlink(dir / "first.kiln"));
    EXPECT_TRUE(fs::is_symlink(dir / "a" / "hop.kiln"));
    EXPECT_EQ(entry_count(dir / "b"), 1u);
}

TEST(OutputFile, RenameOnlyStillReplacesAtomicallyAndKeepsPermissions) {
    // What the .kiln writer uses (no fsync): the old file stays whole until the rename, the mode
    // of the replaced file is kept and no temporary file is left.
    const fs::path dir = temp_dir("output-rename-only");
    write_text(dir / "scene.kiln", "old");
    fs::permissions(dir / "scene.kiln", fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "scene.kiln").string(), format::Durability::RenameOnly).ok());
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>("new"), 3}).ok());
        EXPECT_EQ(read_text(dir / "scene.kiln"), "old");
        EXPECT_EQ(entry_count(dir), 2u);
        ASSERT_TRUE(f.commit().ok());
    }
    EXPECT_EQ(read_text(dir / "scene.kiln"), "new");
    EXPECT_EQ(fs::status(dir / "scene.kiln").permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
    EXPECT_EQ(entry_count(dir), 1u);
}

TEST(OutputFile, RenameOnlyReplacesOnlyTheNameAsRenameDoes) {
    // RenameOnly puts the new file in place by exchanging names and removing the old file under
    // the temporary name: another hard link to the old file keeps the old bytes, as with rename.
    const fs::path dir = temp_dir("output-exchange");
    write_text(dir / "scene.kiln", "old bytes");
    fs::create_hard_link(dir / "scene.kiln", dir / "kept.kiln");
    for (const char* text : {"new", "newer"}) {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "scene.kiln").string(), format::Durability::RenameOnly).ok());
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>(text), std::strlen(text)}).ok());
        ASSERT_TRUE(f.commit().ok());
        EXPECT_EQ(read_text(dir / "scene.kiln"), text);
        EXPECT_EQ(read_text(dir / "kept.kiln"), "old bytes");
        EXPECT_EQ(fs::hard_link_count(dir / "kept.kiln"), 1u);
        EXPECT_EQ(entry_count(dir), 2u); // no temporary left, under either name
    }
}

TEST(OutputFile, WriteAtRewritesBytesOfAFileButNotOfAStream) {
    const fs::path dir = temp_dir("output-write-at");
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "out.bin").string(), format::Durability::RenameOnly).ok());
        ASSERT_TRUE(f.can_write_at());
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>("....body"), 8}).ok());
        ASSERT_TRUE(f.write_at(0, {reinterpret_cast<const uint8_t*>("head"), 4}).ok());
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>("!"), 1}).ok()); // still appends
        ASSERT_TRUE(f.commit().ok());
    }
    EXPECT_EQ(read_text(dir / "out.bin"), "headbody!");
    format::AtomicFile stream;
    ASSERT_TRUE(stream.open("/dev/null").ok());
    EXPECT_FALSE(stream.can_write_at());
    EXPECT_FALSE(stream.write_at(0, {reinterpret_cast<const uint8_t*>("x"), 1}).ok());
    EXPECT_TRUE(stream.commit().ok());
}

TEST(OutputFile, ReserveChangesNoByteOfTheFile) {
    // reserve() preallocates more than is written: the committed file still has exactly the
    // bytes written (the size grows only with writes), and a discarded one leaves nothing.
    const fs::path dir = temp_dir("output-reserve");
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "scene.kiln").string(), format::Durability::RenameOnly).ok());
        f.reserve(uint64_t{1} << 20);
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>("new"), 3}).ok());
        ASSERT_TRUE(f.write_zeros(2).ok());
        ASSERT_TRUE(f.commit().ok());
    }
    EXPECT_EQ(read_text(dir / "scene.kiln"), std::string("new\0\0", 5));
    EXPECT_EQ(fs::file_size(dir / "scene.kiln"), 5u);
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "other.kiln").string(), format::Durability::RenameOnly).ok());
        f.reserve(uint64_t{1} << 20);
    }
    EXPECT_EQ(entry_count(dir), 1u);
}

TEST(OutputFile, DanglingLinkCreatesTheFileItNames) {
    const fs::path dir = temp_dir("output-dangling");
    fs::create_symlink("made.exr", dir / "link.exr");
    ASSERT_TRUE(write_text_atomically(dir / "link.exr", "pixels").ok());
    EXPECT_TRUE(fs::is_symlink(dir / "link.exr"));
    EXPECT_EQ(read_text(dir / "made.exr"), "pixels");
}

TEST(OutputFile, DanglingLinkIntoAMissingFolderFailsAndWritesNothing) {
    const fs::path dir = temp_dir("output-dangling-folder");
    fs::create_symlink("nowhere/made.exr", dir / "link.exr");
    const Status s = write_text_atomically(dir / "link.exr", "pixels");
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("link.exr"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("does not exist"), std::string::npos) << s.message();
    EXPECT_EQ(entry_count(dir), 1u);
}

TEST(OutputFile, FifoIsWrittenDirectlyAndStaysAFifo) {
    const fs::path dir = temp_dir("output-fifo");
    const fs::path fifo = dir / "stream.kiln";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    // The read end opened first and non-blocking: the writer's open does not wait, and a writer
    // that renamed over the FIFO instead would leave this end empty rather than hang the test.
    const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
    ASSERT_GE(reader, 0);
    const Status s = write_text_atomically(fifo, "through the pipe"); // fits the pipe's buffer
    char buffer[64] = {};
    const ssize_t n = ::read(reader, buffer, sizeof(buffer));
    ::close(reader);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(std::string(buffer, n > 0 ? static_cast<size_t>(n) : 0), "through the pipe");
    EXPECT_TRUE(fs::is_fifo(fifo));
    EXPECT_EQ(entry_count(dir), 1u);
}

TEST(OutputFile, CharacterDeviceIsWrittenDirectly) {
    // Checked before writing: were /dev/null taken for a file, writing would rename over it.
    format::OutputTarget target;
    ASSERT_TRUE(format::resolve_output("/dev/null", target).ok());
    ASSERT_EQ(target.kind, OutputTarget::Kind::Stream);
    ASSERT_TRUE(write_text_atomically("/dev/null", "discarded").ok());
    EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST(OutputFile, OwnDescriptorIsWrittenDirectly) {
    int ends[2];
    ASSERT_EQ(::pipe(ends), 0);
    const std::string path = "/dev/fd/" + std::to_string(ends[1]);
    format::OutputTarget target;
    ASSERT_TRUE(format::resolve_output(path, target).ok());
    ASSERT_EQ(target.kind, OutputTarget::Kind::Descriptor);
    EXPECT_EQ(target.descriptor, ends[1]);
    ASSERT_TRUE(write_text_atomically(path, "to the pipe").ok());
    ::close(ends[1]); // the writer closed its duplicate; this is the last write end
    char buffer[64] = {};
    const ssize_t n = ::read(ends[0], buffer, sizeof(buffer));
    ::close(ends[0]);
    EXPECT_EQ(std::string(buffer, n > 0 ? static_cast<size_t>(n) : 0), "to the pipe");
}

TEST(OutputFile, DevStdoutIsDescriptorOne) {
    if (!fs::is_symlink("/dev/stdout"))
        GTEST_SKIP() << "/dev/stdout is not a symbolic link here";
    format::OutputTarget target;
    ASSERT_TRUE(format::resolve_output("/dev/stdout", target).ok());
    EXPECT_EQ(target.kind, OutputTarget::Kind::Descriptor);
    EXPECT_EQ(target.descriptor, 1);
}

TEST(OutputFile, DirectoryIsRefusedAndLeftAlone) {
    const fs::path dir = temp_dir("output-dir");
    fs::create_directories(dir / "out");
    fs::create_symlink("out", dir / "link");
    for (const fs::path& p : {dir / "out", dir / "link"}) {
        const Status s = write_text_atomically(p, "x");
        ASSERT_FALSE(s.ok());
        EXPECT_NE(s.message().find("is a directory"), std::string::npos) << s.message();
    }
    EXPECT_TRUE(fs::is_empty(dir / "out"));
    EXPECT_EQ(entry_count(dir), 2u);
}

TEST(OutputFile, LinkLoopIsRefused) {
    const fs::path dir = temp_dir("output-loop");
    fs::create_symlink("b", dir / "a");
    fs::create_symlink("a", dir / "b");
    const Status s = write_text_atomically(dir / "a", "x");
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("too many levels of symbolic links"), std::string::npos)
        << s.message();
}

TEST(OutputFile, UncommittedWriteThroughALinkLeavesNoTemporary) {
    const fs::path dir = temp_dir("output-discard");
    fs::create_directories(dir / "target");
    write_text(dir / "target" / "real.kiln", "old");
    fs::create_symlink("target/real.kiln", dir / "link.kiln");
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "link.kiln").string()).ok());
        ASSERT_TRUE(f.write({reinterpret_cast<const uint8_t*>("half"), 4}).ok());
    } // destroyed before commit, as when a compile fails half-way
    EXPECT_EQ(read_text(dir / "target" / "real.kiln"), "old");
    EXPECT_EQ(entry_count(dir / "target"), 1u);
}

TEST(OutputFile, ReplacedFileKeepsItsPermissions) {
    const fs::path dir = temp_dir("output-mode");
    write_text(dir / "private.json", "old");
    fs::permissions(dir / "private.json", fs::perms::owner_read | fs::perms::owner_write);
    ASSERT_TRUE(write_text_atomically(dir / "private.json", "new").ok());
    EXPECT_EQ(fs::status(dir / "private.json").permissions(),
              fs::perms::owner_read | fs::perms::owner_write);
}

TEST(OutputFile, OutputThatIsTheInputIsRefused) {
    const fs::path dir = temp_dir("output-input");
    write_text(dir / "scene.json", "{}");
    fs::create_symlink("scene.json", dir / "alias.json");
    fs::create_hard_link(dir / "scene.json", dir / "hard.json");
    const std::string input = (dir / "scene.json").string();
    for (const fs::path& out :
         {dir / "scene.json", dir / "alias.json", dir / "hard.json", dir / "." / "scene.json"}) {
        const Status s = format::check_output_path(out.string(), input);
        ASSERT_FALSE(s.ok()) << out;
        EXPECT_NE(s.message().find("is the input file"), std::string::npos) << s.message();
    }
    EXPECT_TRUE(format::check_output_path((dir / "scene.kiln").string(), input).ok());
    EXPECT_FALSE(format::check_output_path((dir / "missing" / "scene.kiln").string(), input).ok());
}

} // namespace
} // namespace kiln::test
