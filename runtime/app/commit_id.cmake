# Writes OUT (a header defining KILN_COMMIT) from the git checkout at SOURCE_DIR; run at every
# build, it only touches OUT when the commit changed, so nothing rebuilds otherwise.
# --no-optional-locks: reading the state must never take .git/index.lock from a concurrent commit.
execute_process(COMMAND git --no-optional-locks -C "${SOURCE_DIR}" rev-parse --short=12 HEAD
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR commit STREQUAL "")
    set(commit "unknown")
else()
    execute_process(COMMAND git --no-optional-locks -C "${SOURCE_DIR}" diff --quiet HEAD --
                    RESULT_VARIABLE dirty ERROR_QUIET)
    if(NOT dirty EQUAL 0)
        string(APPEND commit "-dirty")
    endif()
endif()
file(WRITE "${OUT}.tmp" "#define KILN_COMMIT \"${commit}\"\n")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.tmp")
