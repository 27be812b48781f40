/// \file
/// Legacy `.txt` scenes on top of the translation (scene_txt.cpp): loading through the JSON front
/// end with its messages moved back to source lines, and `kiln-compile --to-json`.

#include "compiler/scene_json.h"
#include "compiler/scene_txt.h"
#include "format/output_file.h"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace kiln::compiler {

namespace {

using Json = nlohmann::ordered_json;
using SourceMap = std::vector<std::pair<std::string, std::string>>;

/// "file: /pointer: message" from the JSON front end, as "file:line: TOKEN: message" when the
/// pointer (or the nearest enclosing one) came from a line.
std::string relocate(const std::string& message, const std::string& path, const SourceMap& sources) {
    const std::string prefix = path + ": /";
    if (message.compare(0, prefix.size(), prefix) != 0) return message;
    const size_t colon = message.find(": ", prefix.size());
    if (colon == std::string::npos) return message;
    const std::string pointer = message.substr(path.size() + 2, colon - path.size() - 2);
    const std::pair<std::string, std::string>* best = nullptr;
    for (const auto& s : sources) {
        const bool encloses = pointer.compare(0, s.first.size(), s.first) == 0 &&
                              (pointer.size() == s.first.size() || pointer[s.first.size()] == '/');
        if (encloses && (!best || s.first.size() > best->first.size())) best = &s;
    }
    return best ? best->second + message.substr(colon) : message;
}

/// The document as text. The reader refuses malformed UTF-8 with its line before this; replacing
/// any that got through keeps nlohmann from throwing.
std::string dump(const Json& doc, int indent) { return doc.dump(indent, ' ', false, Json::error_handler_t::replace); }

Status read_text(const std::string& path, std::string& text) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::error(path + ": cannot open scene file");
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
    return Status::success();
}

} // namespace

Status load_scene_txt_text(const std::string& text, const std::string& path, const TxtSceneOptions& options,
                           SceneIR& out) {
    TxtTranslation t;
    KILN_TRY(translate_txt_scene(text, path, options, t));
    const size_t first = out.warnings.size();
    const Status s = load_scene_json_text(dump(t.document, -1), path, out, SceneLoadOptions{options.lenient, options.search_paths});
    for (size_t i = first; i < out.warnings.size(); ++i) out.warnings[i] = relocate(out.warnings[i], path, t.sources);
    out.warnings.insert(out.warnings.begin() + static_cast<std::ptrdiff_t>(first), t.warnings.begin(), t.warnings.end());
    if (!s.ok()) return Status::error(relocate(s.message(), path, t.sources));
    return Status::success();
}

Status load_scene_txt(const std::string& path, const TxtSceneOptions& options, SceneIR& out) {
    std::string text;
    KILN_TRY(read_text(path, text));
    return load_scene_txt_text(text, path, options, out);
}

Status write_txt_scene_as_json(const std::string& txt_path, const std::string& json_path,
                               const TxtSceneOptions& options, uint64_t& bytes_written,
                               std::vector<std::string>& warnings) {
    namespace fs = std::filesystem;
    const fs::path from = fs::absolute(fs::path(txt_path)).parent_path().lexically_normal();
    const fs::path to = fs::absolute(fs::path(json_path)).parent_path().lexically_normal();
    if (fs::absolute(fs::path(txt_path)).lexically_normal() == fs::absolute(fs::path(json_path)).lexically_normal())
        return Status::error(json_path + ": --to-json would overwrite its own input; give another -o");
    std::string text;
    KILN_TRY(read_text(txt_path, text));
    TxtTranslation t;
    KILN_TRY(translate_txt_scene(text, txt_path, options, t));
    warnings.insert(warnings.end(), t.warnings.begin(), t.warnings.end());
    // Mesh paths are relative to the scene file; keep them valid from where the JSON goes.
    for (Json& obj : t.document["Objects"]) {
        if (!obj.contains("FILE") || from == to) continue;
        const fs::path p = obj["FILE"].get<std::string>();
        if (p.is_absolute()) continue;
        const fs::path rebased = (from / p).lexically_normal().lexically_relative(to);
        obj["FILE"] = rebased.empty() ? (from / p).lexically_normal().generic_string() : rebased.generic_string();
    }
    const std::string json = dump(t.document, 4) + "\n";
    // The shared writer: through symbolic links, straight to pipes and devices, atomic otherwise.
    const auto* data = reinterpret_cast<const uint8_t*>(json.data());
    if (const Status s = format::write_file_atomically(json_path, {data, json.size()}); !s.ok())
        return Status::error(json_path + ": cannot write the JSON scene (" + s.message() + ")");
    bytes_written = json.size();
    return Status::success();
}

} // namespace kiln::compiler
