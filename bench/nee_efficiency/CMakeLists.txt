# nee_efficiency: 1 / (variance x time) of NEE + MIS against BSDF sampling (bench/nee_efficiency.sh).
add_executable(nee_efficiency main.cpp)
target_link_libraries(nee_efficiency PRIVATE kiln_render_app kiln_runtime_host kiln_format_io)
