# Image files through OpenImageIO, loaded as a plug-in on first use (see image_file.h for why).
add_library(scanrig_oiio_plugin MODULE oiio_plugin.cpp)
target_include_directories(scanrig_oiio_plugin PRIVATE ${SCANRIG_GEOMETRY_ROOT})
target_link_libraries(scanrig_oiio_plugin PRIVATE PkgConfig::OIIO absl::status)
set_target_properties(scanrig_oiio_plugin PROPERTIES
  CXX_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
scanrig_warnings(scanrig_oiio_plugin)

scanrig_library(scanrig_imageio
  SOURCES image_file.cpp
  DEPS scanrig_core
  PRIVATE_DEPS ${CMAKE_DL_LIBS})
target_compile_definitions(scanrig_imageio
  PRIVATE SCANRIG_OIIO_PLUGIN_PATH="$<TARGET_FILE:scanrig_oiio_plugin>")
add_dependencies(scanrig_imageio scanrig_oiio_plugin)
