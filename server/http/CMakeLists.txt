#scanrig_http : an HTTP / 1.1 server over Debian's cpp-httplib with OpenAPI-style route templates,
#a route table, CORS and the project's error model as JSON (server/http/http_server.h).
#PUBLIC : includers of < httplib.h> need the library's feature macros (its structs depend on them).
add_library(scanrig_http STATIC http_server.cpp)
    target_include_directories(scanrig_http PUBLIC ${CMAKE_SOURCE_DIR})
        target_link_libraries(scanrig_http PUBLIC scanrig_core PkgConfig::HTTPLIB PRIVATE
                                  nlohmann_json::nlohmann_json spdlog::spdlog)
            scanrig_warnings(scanrig_http)
