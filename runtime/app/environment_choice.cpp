#include "runtime/app/environment_choice.h"

#include <cctype>

namespace kiln::app {

Status resolve_environment(const format::KilnFile& file, const SceneView& view, const std::string& choice,
                           uint32_t& index) {
    if (choice == "none") {
        index = format::kNone;
        return Status::success();
    }
    bool digits = !choice.empty();
    for (char c : choice) digits = digits && std::isdigit(static_cast<unsigned char>(c)) != 0;
    if (digits && choice.size() < 10) {
        const unsigned long i = std::stoul(choice);
        if (i < view.environment_count) {
            index = static_cast<uint32_t>(i);
            return Status::success();
        }
    }
    std::string names;
    for (uint32_t i = 0; i < view.environment_count; ++i) {
        const format::EnvironmentMap& e = view.environments[i];
        if (choice == file.string(e.name) || choice == file.string(e.source_file)) {
            index = i;
            return Status::success();
        }
        names += (names.empty() ? "" : ", ") + std::to_string(i) + " " + file.string(e.name);
    }
    return Status::error("--env: " + file.path() + " has no environment map '" + choice + "' (" +
                         (names.empty() ? std::string("it has none") : "maps: " + names + ", or none") + ")");
}

} // namespace kiln::app
