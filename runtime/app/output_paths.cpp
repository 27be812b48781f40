#include "runtime/app/output_paths.h"

#include "format/output_file.h"

namespace kiln::app {

Status check_output_path(const std::string& option, const std::string& path,
                         const std::string& input) {
    const Status s = format::check_output_path(path, input);
    return s.ok() ? s : Status::error(option + " " + s.message());
}

} // namespace kiln::app
