kiln_add_test(test_runtime_core
    SOURCES test_sampling.cpp test_bsdf.cpp test_furnace.cpp
    LIBS kiln_runtime_core)
