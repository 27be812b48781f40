#pragma once
/// \file
/// What kiln-compile prints about a compile: the `-v` details and the `--json` summary (schema
/// kiln-compile/1, docs/kiln-compile.md).

#include "compiler/compile.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

namespace kiln::compiler {

/// The process's peak resident set size in MiB (getrusage), 0 when unknown.
double peak_rss_mib();

/// Stage timings, counts and BVH figures, a line each, to `out` (`-v`).
void print_compile_details(const CompileOptions& options, const CompileReport& report,
                           std::FILE* out);

/// The `--json` summary of a compile that wrote its output.
nlohmann::ordered_json compile_summary_json(const CompileOptions& options,
                                            const CompileReport& report);

/// The `--json` summary of a compile that failed: the error and the warnings gathered before it.
nlohmann::ordered_json compile_failure_json(const CompileOptions& options,
                                            const CompileReport& report, const std::string& error);

} // namespace kiln::compiler
