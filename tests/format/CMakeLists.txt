kiln_add_test(test_format
    SOURCES test_format_roundtrip.cpp test_format_validation.cpp test_format_contents.cpp
            test_format_golden.cpp test_format_spec.cpp test_bvh_stats.cpp test_format_writer.cpp
            test_format_textures.cpp test_format_uv_set1.cpp test_format_trace_bvh.cpp test_parallel.cpp
            test_output_file.cpp test_file_kind.cpp test_format_instances.cpp
    LIBS kiln_format_io)

# kiln-dump smoke tests on the checked-in golden file and on corrupted copies of it.
set(KILN_GOLDEN_FILE ${PROJECT_SOURCE_DIR}/tests/data/golden_tiny.kiln)
add_test(NAME kiln_dump.text COMMAND kiln-dump ${KILN_GOLDEN_FILE} --materials --objects)
set_tests_properties(kiln_dump.text PROPERTIES PASS_REGULAR_EXPRESSION
    "format version +1\\.5 .*generator +kiln-format-tests.*SAH cost +3\\.964286 recomputed")
add_test(NAME kiln_dump.json COMMAND kiln-dump ${KILN_GOLDEN_FILE} --json)
set_tests_properties(kiln_dump.json PROPERTIES PASS_REGULAR_EXPRESSION
    "\"schema\": \"kiln-dump/1\".*\"triangles\": 2,.*\"leaf_nodes\": 3,")
add_test(NAME kiln_dump.sections COMMAND kiln-dump ${KILN_GOLDEN_FILE} --sections)
set_tests_properties(kiln_dump.sections PROPERTIES PASS_REGULAR_EXPRESSION "Sections \\(10\\)"
    FAIL_REGULAR_EXPRESSION "BVH")
# A two-level file (format 1.5, tests/data/golden_instanced.kiln: 3 instances of 2 Blas): the
# world tree counts its instance leaf, the Instancing block stored vs effective triangles.
set(KILN_GOLDEN_INSTANCED ${PROJECT_SOURCE_DIR}/tests/data/golden_instanced.kiln)
add_test(NAME kiln_dump.instanced_text COMMAND kiln-dump ${KILN_GOLDEN_INSTANCED})
set_tests_properties(kiln_dump.instanced_text PROPERTIES PASS_REGULAR_EXPRESSION
    "BVH \\(world tree[^\n]*\n.*leaves +3 \\(1 triangle, 1 analytic, 1 instance\\).*Instancing\n +instances +3 \\(1 mirrored\\)\n +unique meshes +2 \\(Blas\\)\n +triangles +5 stored \\(2 world, 3 in Blas\\), 7 effective.*\\[0\\] quad\\.obj: 2 triangles, 2 instances, 3 nodes, depth 1, SAH 5\n +\\[1\\] triangle\\.ply: 1 triangle, 1 instance, 1 node, depth 0.*\\[1\\] inst 0 ")
add_test(NAME kiln_dump.instanced_json COMMAND kiln-dump ${KILN_GOLDEN_INSTANCED} --json)
set_tests_properties(kiln_dump.instanced_json PROPERTIES PASS_REGULAR_EXPRESSION
    "\"instance_leaves\": 1,.*\"instancing\": {\n +\"instances\": 3,.*\"effective_triangles\": 7,.*\"kind\": \"instance_triangle\",\n +\"primitive\": 2,.*\"instance\": 0")
# A byte flipped inside the first section: rejected with the checksum message, exit code 1.
set(KILN_DUMP_CORRUPT ${CMAKE_CURRENT_BINARY_DIR}/corrupt_tiny.kiln)
add_test(NAME kiln_dump.rejects_corrupted_copy
    COMMAND sh -c "cp \"$1\" \"$2\" && chmod u+w \"$2\" && printf 'X' | dd of=\"$2\" bs=1 seek=1000 conv=notrunc 2>/dev/null && \"$0\" \"$2\"; echo \"exit=$?\""
            $<TARGET_FILE:kiln-dump> ${KILN_GOLDEN_FILE} ${KILN_DUMP_CORRUPT})
set_tests_properties(kiln_dump.rejects_corrupted_copy PROPERTIES PASS_REGULAR_EXPRESSION
    "invalid file: [^\n]*corrupt_tiny\\.kiln: section [0-9]+ \\([A-Za-z]+\\): checksum mismatch[^\n]*\nexit=1")
# A truncated copy: rejected, exit code 1.
add_test(NAME kiln_dump.rejects_truncated_copy
    COMMAND sh -c "head -c 700 \"$1\" > \"$2\" && \"$0\" \"$2\"; echo \"exit=$?\""
            $<TARGET_FILE:kiln-dump> ${KILN_GOLDEN_FILE} ${CMAKE_CURRENT_BINARY_DIR}/truncated_tiny.kiln)
set_tests_properties(kiln_dump.rejects_truncated_copy PROPERTIES PASS_REGULAR_EXPRESSION
    "truncated_tiny\\.kiln: header says [0-9]+ bytes, file has 700 \\(truncated\\)[^\n]*\nexit=1")
# The --json output against the documented schema, where Python has jsonschema.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
    # The BVH histograms of --json sum to the node counts (tools/dump_report.cpp, docs/kiln-dump.md).
    add_test(NAME kiln_dump.bvh_histograms_sum_to_node_counts
        COMMAND sh -c "\"$0\" \"$1\" --json --epo > \"$2\" && \"$3\" \"$4\" \"$2\""
                $<TARGET_FILE:kiln-dump> ${KILN_GOLDEN_FILE} ${CMAKE_CURRENT_BINARY_DIR}/golden_bvh_report.json
                ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_dump_bvh_sums.py)
    set_tests_properties(kiln_dump.bvh_histograms_sum_to_node_counts PROPERTIES
        PASS_REGULAR_EXPRESSION "kiln-dump BVH histograms consistent")
    execute_process(COMMAND ${Python3_EXECUTABLE} -c "import jsonschema" RESULT_VARIABLE KILN_NO_JSONSCHEMA
                    OUTPUT_QUIET ERROR_QUIET)
    if(KILN_NO_JSONSCHEMA EQUAL 0)
        add_test(NAME kiln_dump.json_schema
            COMMAND sh -c "\"$0\" \"$1\" --json --materials --objects > \"$2\" && \"$3\" \"$4\" \"$5\" \"$2\""
                    $<TARGET_FILE:kiln-dump> ${KILN_GOLDEN_FILE} ${CMAKE_CURRENT_BINARY_DIR}/golden_report.json
                    ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_json_schema.py
                    ${PROJECT_SOURCE_DIR}/tools/kiln_dump.schema.json)
        set_tests_properties(kiln_dump.json_schema PROPERTIES PASS_REGULAR_EXPRESSION "valid kiln-dump/1 report")
        add_test(NAME kiln_dump.instanced_json_schema
            COMMAND sh -c "\"$0\" \"$1\" --json --materials --objects --epo > \"$2\" && \"$3\" \"$4\" \"$5\" \"$2\" && \"$3\" \"$6\" \"$2\""
                    $<TARGET_FILE:kiln-dump> ${KILN_GOLDEN_INSTANCED} ${CMAKE_CURRENT_BINARY_DIR}/instanced_report.json
                    ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_json_schema.py
                    ${PROJECT_SOURCE_DIR}/tools/kiln_dump.schema.json ${CMAKE_CURRENT_SOURCE_DIR}/check_dump_bvh_sums.py)
        set_tests_properties(kiln_dump.instanced_json_schema PROPERTIES PASS_REGULAR_EXPRESSION
            "valid kiln-dump/1 report\nkiln-dump BVH histograms consistent")
    endif()
endif()

# kiln-dump --export-triangles: the golden file's 2 triangles as a uint32 count and 3 float4 each
# (100 bytes), the first vertex (-2, 0, -2, 0), in the file's order.
if(Python3_EXECUTABLE)
    set(KILN_SOUP ${CMAKE_CURRENT_BINARY_DIR}/golden_triangles.bin)
    add_test(NAME kiln_dump.export_triangles
        COMMAND sh -c "\"$0\" \"$1\" --export-triangles \"$2\" && \"$3\" -c \"import struct,sys; b=open(sys.argv[1],'rb').read(); n=struct.unpack('<I',b[:4])[0]; v=struct.unpack('<24f',b[4:]); print('soup', n, len(b), v[:4])\" \"$2\""
                $<TARGET_FILE:kiln-dump> ${KILN_GOLDEN_FILE} ${KILN_SOUP} ${Python3_EXECUTABLE})
    set_tests_properties(kiln_dump.export_triangles PROPERTIES
        PASS_REGULAR_EXPRESSION "soup 2 100 \\(-2\\.0, 0\\.0, -2\\.0, 0\\.0\\)")
endif()
