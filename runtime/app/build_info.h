#pragma once
/// \file
/// The git commit kiln-render was built from (runtime/app/commit_id.cmake writes it at every
/// build), for --version and the EXR header.

namespace kiln::app {

/// Short commit hash, "-dirty" when tracked files differed from it, "unknown" outside a checkout.
const char* build_commit();

} // namespace kiln::app
