# Fuzz targets (docs/fuzzing.md). Each fuzz_<name>.cpp defines LLVMFuzzerTestOneInput.
#  - Always: a GoogleTest replaying tests/fuzz/regressions/<name>/ and tests/fuzz/corpus/<name>/
#    through that entry point (no libFuzzer), so every kept finding is re-run by ctest.
#  - With -DKILN_FUZZ=ON (clang): the libFuzzer executable kiln_fuzz_<name>.
set(KILN_FUZZ_COMPILER_LIBS kiln_compiler kiln_runtime_cpu kiln_runtime_host kiln_format_io)
set(KILN_FUZZ_RUNTIME_LIBS kiln_runtime_cpu kiln_runtime_host kiln_format_io)

function(kiln_fuzz_target name suite)
    cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
    kiln_add_test(fuzz_replay_${name} SOURCES fuzz_${name}.cpp replay_test.cpp LIBS ${ARG_LIBS})
    target_compile_definitions(fuzz_replay_${name} PRIVATE KILN_FUZZ_TARGET="${name}"
                                                           KILN_FUZZ_SUITE=${suite})
    target_include_directories(fuzz_replay_${name} PRIVATE ${PROJECT_SOURCE_DIR})
    if(KILN_FUZZ)
        add_executable(kiln_fuzz_${name} fuzz_${name}.cpp)
        target_link_libraries(kiln_fuzz_${name} PRIVATE ${ARG_LIBS} kiln_options)
        target_include_directories(kiln_fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
        target_link_options(kiln_fuzz_${name} PRIVATE -fsanitize=fuzzer)
    endif()
endfunction()

kiln_fuzz_target(kiln FuzzKilnLoader LIBS ${KILN_FUZZ_RUNTIME_LIBS})
kiln_fuzz_target(scene_json FuzzSceneJson LIBS ${KILN_FUZZ_COMPILER_LIBS})
kiln_fuzz_target(scene_txt FuzzSceneTxt LIBS ${KILN_FUZZ_COMPILER_LIBS})
kiln_fuzz_target(gltf FuzzGltfImport LIBS ${KILN_FUZZ_COMPILER_LIBS})
kiln_fuzz_target(obj FuzzObjImport LIBS ${KILN_FUZZ_COMPILER_LIBS})
kiln_fuzz_target(ply FuzzPlyImport LIBS ${KILN_FUZZ_COMPILER_LIBS})
kiln_fuzz_target(image FuzzImageDecode LIBS ${KILN_FUZZ_COMPILER_LIBS})
