kiln_add_test(test_format
    SOURCES test_format_roundtrip.cpp test_format_validation.cpp
    LIBS kiln_format_io)
