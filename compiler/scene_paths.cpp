/// \file
/// Asset path resolution for scene JSONs (compiler/scene_paths.h).

#include "compiler/scene_paths.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iterator>
#include <system_error>

namespace kiln::compiler {

namespace fs = std::filesystem;

namespace {

/// How many of the JSON folder's ancestors are tried as bases (a scene is rarely deeper than
/// this below the folder its paths are relative to).
constexpr int kAncestorLevels = 4;
/// Directory entries the candidate search may visit before it stops.
constexpr size_t kMaxEntriesVisited = 20000;
constexpr int kMaxDepth = 8;
constexpr size_t kMaxCandidates = 3;

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

bool is_file(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

/// `base / rel` with each component matched case-insensitively when the exact one is missing;
/// empty when some component has no match.
fs::path case_insensitive(const fs::path& base, const fs::path& rel) {
    fs::path cur = base;
    for (const fs::path& part : rel) {
        const std::string name = part.string();
        if (name == "." || name == ".." || name.empty()) {
            cur /= part;
            continue;
        }
        std::error_code ec;
        if (fs::exists(cur / part, ec)) {
            cur /= part;
            continue;
        }
        const std::string want = lower(name);
        fs::path match;
        fs::directory_iterator it(cur.empty() ? fs::path(".") : cur, fs::directory_options::skip_permission_denied, ec);
        for (; !ec && it != fs::directory_iterator(); it.increment(ec))
            if (lower(it->path().filename().string()) == want) {
                match = it->path().filename();
                break;
            }
        if (match.empty()) return {};
        cur /= match;
    }
    return cur;
}

/// The written path and, without an extension, the path with each of `extensions`.
std::vector<fs::path> spellings(const fs::path& rel, const std::vector<std::string>& extensions) {
    std::vector<fs::path> out{rel};
    if (!rel.has_extension())
        for (const std::string& e : extensions) out.push_back(fs::path(rel.string() + e));
    return out;
}

/// The path after dropping its first `n` components (and any root).
fs::path drop_leading(const fs::path& p, size_t n) {
    fs::path out;
    size_t i = 0;
    for (const fs::path& part : p.relative_path()) {
        if (i++ >= n) out /= part;
    }
    return out;
}

size_t component_count(const fs::path& p) {
    const fs::path rel = p.relative_path();
    return static_cast<size_t>(std::distance(rel.begin(), rel.end()));
}

struct Base {
    fs::path dir;
    std::string label; ///< how the note names it
};

std::vector<Base> primary_bases(const AssetSearch& s) {
    std::vector<Base> out{{s.scene_dir.empty() ? fs::path(".") : fs::path(s.scene_dir), "the scene's folder"}};
    for (const std::string& d : s.search_paths) out.push_back({d, "--search-path " + d});
    return out;
}

std::vector<Base> fallback_bases(const AssetSearch& s) {
    std::vector<Base> out;
    std::error_code ec;
    const fs::path cwd = fs::current_path(ec);
    if (!ec) out.push_back({cwd, "the working directory"});
    fs::path dir = fs::absolute(s.scene_dir.empty() ? fs::path(".") : fs::path(s.scene_dir), ec).lexically_normal();
    for (int level = 0; level < kAncestorLevels && dir.has_parent_path() && dir.parent_path() != dir; ++level) {
        dir = dir.parent_path();
        out.push_back({dir, "an ancestor of the scene's folder"});
    }
    return out;
}

/// Tries each base with the exact spellings, then case-insensitively.
bool try_bases(const std::vector<Base>& bases, const fs::path& rel, const std::vector<std::string>& extensions,
               bool primary_exact_is_plain, FoundAsset& found) {
    for (int pass = 0; pass < 2; ++pass) {
        for (size_t b = 0; b < bases.size(); ++b) {
            for (const fs::path& r : spellings(rel, extensions)) {
                const fs::path p = pass == 0 ? bases[b].dir / r : case_insensitive(bases[b].dir, r);
                if (p.empty() || !is_file(p)) continue;
                found.path = p.lexically_normal().string();
                const bool plain = pass == 0 && b == 0 && primary_exact_is_plain && r == rel;
                if (!plain)
                    found.note = std::string("'") + rel.generic_string() + "' found as '" + found.path + "' (" +
                                 (pass == 1 ? "another letter case, " : "") +
                                 (r != rel ? "extension added, " : "") + "relative to " + bases[b].label + ")";
                return true;
            }
        }
    }
    return false;
}

/// Files named like `written` (any letter case; without an extension, any of `extensions`, or any
/// extension when that is empty) under `roots`, each walk bounded in entries and depth.
std::vector<fs::path> same_name_files(const std::vector<fs::path>& roots, const fs::path& written,
                                      const std::vector<std::string>& extensions) {
    const std::string want = lower(written.filename().string());
    const bool want_stem = !written.has_extension();
    std::vector<fs::path> hits;
    size_t visited = 0;
    std::error_code ec;
    for (const fs::path& root : roots) {
        fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec);
        for (; !ec && it != fs::recursive_directory_iterator() && visited < kMaxEntriesVisited; it.increment(ec)) {
            ++visited;
            const std::string name = it->path().filename().string();
            if (it.depth() >= kMaxDepth || (!name.empty() && name[0] == '.')) {
                if (it->is_directory(ec)) it.disable_recursion_pending();
                continue;
            }
            const std::string ext = lower(it->path().extension().string());
            const bool ext_ok = extensions.empty() || std::find(extensions.begin(), extensions.end(), ext) != extensions.end();
            const bool match = lower(name) == want || (want_stem && ext_ok && lower(it->path().stem().string()) == want);
            if (match && it->is_regular_file(ec) &&
                std::find(hits.begin(), hits.end(), it->path().lexically_normal()) == hits.end())
                hits.push_back(it->path().lexically_normal());
        }
        ec.clear();
    }
    return hits;
}

} // namespace

bool find_asset(const AssetSearch& search, const std::string& written, const std::vector<std::string>& extensions,
                FoundAsset& found) {
    std::string w = written;
    std::replace(w.begin(), w.end(), '\\', '/');
    found = FoundAsset{};
    const fs::path rel(w);
    if (rel.is_absolute() || rel.has_root_name()) {
        if (is_file(rel)) {
            found.path = rel.lexically_normal().string();
            return true;
        }
    } else {
        if (try_bases(primary_bases(search), rel, extensions, true, found)) return true;
        if (try_bases(fallback_bases(search), rel, extensions, false, found)) return true;
    }
    // A path from the author's machine ("C:/Users/.../scenes/models/x.gltf", "/home/...") or one
    // with extra leading folders: its trailing components under any base.
    // An absolute-looking path may also be a folder + "/obj/x.obj" concatenation in its author's
    // loader: its whole relative part is tried too.
    const size_t n = component_count(rel);
    std::vector<Base> bases = primary_bases(search);
    const std::vector<Base> more = fallback_bases(search);
    bases.insert(bases.end(), more.begin(), more.end());
    const bool rooted = rel.is_absolute() || rel.has_root_name() || rel.has_root_directory();
    for (size_t drop = rooted ? 0 : 1; drop < n; ++drop)
        if (try_bases(bases, drop_leading(rel, drop), extensions, false, found)) {
            found.note = std::string("'") + rel.generic_string() + "' not found; using '" + found.path + "' (its last " +
                         std::to_string(n - drop) + " path component(s) under " +
                         found.note.substr(found.note.rfind("relative to ") + 12);
            return true;
        }
    // Loaders that put a fixed folder in front of the name ("../models/" + name + ".obj"): the one
    // file of that name in the scene's repository (the JSON folder's parent), if it is the only one.
    std::error_code ec;
    const fs::path scene = fs::absolute(search.scene_dir.empty() ? fs::path(".") : fs::path(search.scene_dir), ec);
    const fs::path repo = scene.parent_path() != scene.root_path() ? scene.parent_path() : scene;
    const std::vector<fs::path> hits = same_name_files({repo}, rel, extensions);
    if (hits.size() != 1) return false;
    found.path = hits[0].string();
    found.note = std::string("'") + rel.generic_string() + "' not found; using '" + found.path +
                 "', the only file of that name under " + repo.string();
    return true;
}

std::string describe_missing_asset(const AssetSearch& search, const std::string& written) {
    std::string w = written;
    std::replace(w.begin(), w.end(), '\\', '/');
    std::error_code ec;
    const fs::path scene = fs::absolute(search.scene_dir.empty() ? fs::path(".") : fs::path(search.scene_dir), ec);
    // The scene's folder first, so its own tree is searched before the budget goes; then two
    // ancestors (a repository root, a build folder's parent), never a filesystem root.
    std::vector<fs::path> roots{scene};
    fs::path top = scene;
    for (int level = 0; level < 2 && top.parent_path() != top && top.parent_path() != top.root_path(); ++level) {
        top = top.parent_path();
        roots.push_back(top);
    }
    for (const std::string& d : search.search_paths) roots.push_back(fs::absolute(d, ec));
    std::vector<fs::path> hits = same_name_files(roots, fs::path(w), {});
    // Nearest first: fewest path components away from the scene's folder.
    auto distance = [&](const fs::path& p) { return component_count(p.lexically_relative(scene)); };
    std::stable_sort(hits.begin(), hits.end(), [&](const fs::path& a, const fs::path& b) { return distance(a) < distance(b); });
    std::string msg = "not found (looked relative to the scene's folder";
    for (const std::string& d : search.search_paths) msg += ", " + d;
    msg += ", the working directory and the scene folder's ancestors, also in other letter cases)";
    if (hits.empty()) return msg + "; no file of that name under " + top.string() + " (add --search-path DIR)";
    msg += "; files of that name: ";
    for (size_t i = 0; i < hits.size() && i < kMaxCandidates; ++i) msg += (i ? ", " : "") + hits[i].string();
    if (hits.size() > kMaxCandidates) msg += " (and " + std::to_string(hits.size() - kMaxCandidates) + " more)";
    return msg + " (fix the path or add --search-path DIR)";
}

} // namespace kiln::compiler
