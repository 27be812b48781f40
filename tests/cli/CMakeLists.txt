# End-to-end tests through the command-line tools.

# kiln-compile's compile cache is on by default: these tests keep it in the build folder, never in
# the user's ~/.cache/kiln. Deferred to the end of this file, so it covers every test added below
# (a test that sets KILN_CACHE_DIR itself overrides it).
function(kiln_cli_tests_cache_in_build_folder)
    get_property(_kiln_tests DIRECTORY PROPERTY TESTS)
    if(_kiln_tests)
        set_property(TEST ${_kiln_tests} APPEND PROPERTY ENVIRONMENT "KILN_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/compile-cache")
    endif()
endfunction()
cmake_language(DEFER CALL kiln_cli_tests_cache_in_build_folder)

add_test(NAME Cli.EverySeedSceneCompilesDumpsAndRenders
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/seed_scenes.sh ${PROJECT_BINARY_DIR} ${KILN_SHARED_ASSETS_DIR})
set_tests_properties(Cli.EverySeedSceneCompilesDumpsAndRenders PROPERTIES
    TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIP:")

# Bad input reaches the user as a located message and a non-zero exit, and leaves no output.
add_test(NAME Cli.SyntaxErrorGivesLineAndColumn
         COMMAND sh -c "$<TARGET_FILE:kiln-compile> ${PROJECT_SOURCE_DIR}/tests/data/scenes/bad_syntax.json -o ${CMAKE_CURRENT_BINARY_DIR}/bad.kiln; test $? -ne 0 && test ! -e ${CMAKE_CURRENT_BINARY_DIR}/bad.kiln && echo EXIT_NONZERO")
set_tests_properties(Cli.SyntaxErrorGivesLineAndColumn PROPERTIES
    PASS_REGULAR_EXPRESSION "bad_syntax.json:[0-9]+:[0-9]+:.*EXIT_NONZERO")
add_test(NAME Cli.UnknownMaterialNamesTheObject
         COMMAND sh -c "$<TARGET_FILE:kiln-compile> ${PROJECT_SOURCE_DIR}/tests/data/scenes/bad_unknown_material.json -o ${CMAKE_CURRENT_BINARY_DIR}/bad2.kiln 2>&1; test $? -ne 0 && echo EXIT_NONZERO")
set_tests_properties(Cli.UnknownMaterialNamesTheObject PROPERTIES
    PASS_REGULAR_EXPRESSION "/Objects/[0-9]+/MATERIAL.*EXIT_NONZERO")
add_test(NAME Cli.RenderRefusesTruncatedFile
         COMMAND sh -c "head -c 100 ${PROJECT_SOURCE_DIR}/tests/data/golden_tiny.kiln > ${CMAKE_CURRENT_BINARY_DIR}/trunc.kiln; $<TARGET_FILE:kiln-render> ${CMAKE_CURRENT_BINARY_DIR}/trunc.kiln -o ${CMAKE_CURRENT_BINARY_DIR}/t.png 2>&1; test $? -ne 0 && test ! -e ${CMAKE_CURRENT_BINARY_DIR}/t.png && echo EXIT_NONZERO")
set_tests_properties(Cli.RenderRefusesTruncatedFile PROPERTIES
    PASS_REGULAR_EXPRESSION "trunc.kiln:.*EXIT_NONZERO")
add_test(NAME Cli.MeshFileGivenAsSceneIsExplained
         COMMAND sh -c "$<TARGET_FILE:kiln-compile> ${PROJECT_SOURCE_DIR}/tests/data/scenes/meshes/tetra.ply -o ${CMAKE_CURRENT_BINARY_DIR}/mesh.kiln 2>&1; test $? -ne 0 && test ! -e ${CMAKE_CURRENT_BINARY_DIR}/mesh.kiln && echo EXIT_NONZERO")
set_tests_properties(Cli.MeshFileGivenAsSceneIsExplained PROPERTIES
    PASS_REGULAR_EXPRESSION "tetra.ply: this is a mesh file.*EXIT_NONZERO")
# kiln-compile / kiln-dump at the command line: outputs never over the input or into a folder,
# written through links and into pipes; wrong kinds of input explained; exit codes; --json
# (tests/cli/compile_dump_cli.sh, one case per test).
find_package(Python3 COMPONENTS Interpreter QUIET)
foreach(_kiln_case output_is_input output_dir_fails_fast output_through_link_and_fifo wrong_input_kind
                   usage_exit_codes dump_version json_summary json_failure)
    add_test(NAME Cli.CompileDump.${_kiln_case}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compile_dump_cli.sh ${_kiln_case} ${PROJECT_BINARY_DIR}
                     ${PROJECT_SOURCE_DIR} "${Python3_EXECUTABLE}")
    set_tests_properties(Cli.CompileDump.${_kiln_case} PROPERTIES
        PASS_REGULAR_EXPRESSION ": OK" SKIP_REGULAR_EXPRESSION "SKIP:" TIMEOUT 60)
endforeach()
# kiln-render at the command line (tests/cli/render_cli.sh, one case per test).
foreach(_kiln_case huge_film_refused tile_overflow stats_json_stdout outputs_refused_up_front
                   output_through_link number_messages wrong_file_explained no_driver_message
                   usage_exit_codes cuda_options_warned_on_cpu progress_without_terminal
                   exr_metadata_and_albedo)
    add_test(NAME Cli.Render.${_kiln_case}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/render_cli.sh ${_kiln_case} ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
    set_tests_properties(Cli.Render.${_kiln_case} PROPERTIES
        PASS_REGULAR_EXPRESSION ": OK" SKIP_REGULAR_EXPRESSION "SKIP:" TIMEOUT 60)
endforeach()
# kiln-render --target-noise (tests/cli/adaptive_cli.sh, one case per test).
foreach(_kiln_case option_errors deterministic stats_and_aov resume)
    add_test(NAME Cli.Adaptive.${_kiln_case}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/adaptive_cli.sh ${_kiln_case} ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
    set_tests_properties(Cli.Adaptive.${_kiln_case} PROPERTIES
        PASS_REGULAR_EXPRESSION ": OK" SKIP_REGULAR_EXPRESSION "SKIP:" TIMEOUT 60)
endforeach()
# Student scenes (issue 15): the warnings gathered before an error reach stderr with it; the mesh the
# scene names is found through --search-path (given before the scene: it takes one folder).
add_test(NAME Cli.WarningsBeforeAnErrorArePrinted
         COMMAND sh -c "$<TARGET_FILE:kiln-compile> ${PROJECT_SOURCE_DIR}/tests/data/scenes/bad_alias_then_missing.json -o ${CMAKE_CURRENT_BINARY_DIR}/alias.kiln 2>&1; test $? -eq 1 && test ! -e ${CMAKE_CURRENT_BINARY_DIR}/alias.kiln && echo EXIT_ONE")
set_tests_properties(Cli.WarningsBeforeAnErrorArePrinted PROPERTIES
    PASS_REGULAR_EXPRESSION "warning: [^\n]*read as Dielectric \\(IOR 1.5 from \"ETA\"\\).*error: [^\n]*/Objects/1/FILENAME: mesh file 'nowhere.ply' not found.*EXIT_ONE")
add_test(NAME Cli.SearchPathFindsTheMesh
         COMMAND sh -c "$<TARGET_FILE:kiln-compile> --search-path ${PROJECT_SOURCE_DIR}/tests/data/scenes/meshes ${PROJECT_SOURCE_DIR}/tests/data/scenes/search_path_scene.json -o ${CMAKE_CURRENT_BINARY_DIR}/alias_found.kiln 2>&1 && test -s ${CMAKE_CURRENT_BINARY_DIR}/alias_found.kiln && echo COMPILED")
set_tests_properties(Cli.SearchPathFindsTheMesh PROPERTIES
    PASS_REGULAR_EXPRESSION "relative to --search-path .*COMPILED")
# --max-memory: past the bound the compile ends with a message, exit 1 and no output (or temporary).
add_test(NAME Cli.CompileOverMemoryBoundFailsCleanly
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/memory_bound.sh $<TARGET_FILE:kiln-compile> ${CMAKE_CURRENT_BINARY_DIR}/memory_bound)
set_tests_properties(Cli.CompileOverMemoryBoundFailsCleanly PROPERTIES PASS_REGULAR_EXPRESSION "memory bound: .*OK")

# Checkpoint/resume (SIGKILL at random moments, bit-identical result), SIGTERM, refusals, and a full
# disk during a checkpoint or a compile (tests/cli/checkpoint_resume.sh).
add_test(NAME Cli.CheckpointResumeIsBitIdenticalAndFaultsAreClean
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint_resume.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Cli.CheckpointResumeIsBitIdenticalAndFaultsAreClean PROPERTIES
    TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIP:")

# kiln-render-mpi on 3 CPU ranks equals the single-process image within the summation bound; rank
# failures end the job (tests/cli/mpi_render.sh; skips when kiln-render-mpi was not built).
add_test(NAME Cli.MpiRanksGiveTheSingleProcessImage
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_render.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Cli.MpiRanksGiveTheSingleProcessImage PROPERTIES
    TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIP:")

# Legacy .txt scenes through kiln-compile: --frame, --to-json, located errors, --lenient
# (tests/cli/legacy_txt.sh).
add_test(NAME Cli.LegacyTxtScenesCompileWithFrameToJsonAndLocatedErrors
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/legacy_txt.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Cli.LegacyTxtScenesCompileWithFrameToJsonAndLocatedErrors PROPERTIES TIMEOUT 120)
# kiln-compile --instancing (issue 16): auto gives Blas + Instances kiln-dump accepts, off the
# single-level file, a bad value exit 2 (tests/cli/instancing_cli.sh).
add_test(NAME Cli.Instancing
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/instancing_cli.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Cli.Instancing PROPERTIES PASS_REGULAR_EXPRESSION "instancing_cli: OK" TIMEOUT 60)
# The compile cache (issue 18 part 2; tests/cli/compile_cache_cli.sh, one case per test): parallel
# compiles on one folder, eviction under --cache-size, --cache-info and the options, an unusable
# default folder.
foreach(_kiln_case parallel eviction info_and_options unusable_default)
    add_test(NAME Cli.CompileCache.${_kiln_case}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compile_cache_cli.sh ${_kiln_case} ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
    set_tests_properties(Cli.CompileCache.${_kiln_case} PROPERTIES
        PASS_REGULAR_EXPRESSION ": OK" SKIP_REGULAR_EXPRESSION "SKIP:" TIMEOUT 60)
endforeach()
# kiln-compile's OpenImageIO plugin (tests/cli/image_plugin_cli.sh): not linked, loaded only for an
# image the cache lacks, found in the bundle layout, and a missing or foreign plugin names the image.
add_test(NAME Cli.ImagePlugin
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/image_plugin_cli.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Cli.ImagePlugin PROPERTIES PASS_REGULAR_EXPRESSION "image_plugin_cli: OK" TIMEOUT 60)
# kiln-render --cpu-bvh (issue 19): the wide tree and the reference traversal give the same image,
# single-level and instanced; a bad value exits 2 (tests/cli/cpu_bvh_cli.sh).
add_test(NAME Cli.CpuBvh
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cpu_bvh_cli.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Cli.CpuBvh PROPERTIES PASS_REGULAR_EXPRESSION "cpu_bvh_cli: OK" TIMEOUT 60)
