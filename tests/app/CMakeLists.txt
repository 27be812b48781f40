# kiln-render's multi-device driver and the combination of several renderers' sums
# (runtime/app/multi_device.h, runtime/app/accumulation.h), over CPU backends.
kiln_add_test(test_multi_device
    SOURCES test_multi_device.cpp
    LIBS kiln_render_app)
# kiln-render's up-front checks: option messages, host memory, output paths, non-.kiln inputs.
kiln_add_test(test_render_checks
    SOURCES test_render_checks.cpp
    LIBS kiln_render_app)
# Adaptive sampling (runtime/app/adaptive.h): the rule, and CPU renders of small compiled scenes.
kiln_add_test(test_adaptive
    SOURCES test_adaptive.cpp
    LIBS kiln_render_app)
# kiln-render --display-server (runtime/app/display_client.h): tev's packets, the checks, and the
# client against a local listener that decodes the protocol (tests/app/tev_listener.h).
kiln_add_test(test_display_client
    SOURCES test_display_client.cpp
    LIBS kiln_render_app)
# kiln-render --display-server end to end against the same listener: the final update equals the
# written EXR, an absent viewer or one that closes mid-render does not stop the render.
kiln_add_test(test_display_render
    SOURCES test_display_render.cpp
    LIBS kiln_image)
target_compile_definitions(test_display_render PRIVATE KILN_RENDER_EXE="$<TARGET_FILE:kiln-render>")
add_dependencies(test_display_render kiln-render)
