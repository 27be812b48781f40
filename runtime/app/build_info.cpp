#include "runtime/app/build_info.h"

#include "kiln_commit.h" // generated: #define KILN_COMMIT "..."

namespace kiln::app {

const char* build_commit() {
    return KILN_COMMIT;
}

} // namespace kiln::app
