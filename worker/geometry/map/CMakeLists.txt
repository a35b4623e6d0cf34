# Paper section 5: normal-volume mapping (Eq. 19-21) and the displacement image.
scanrig_library(scanrig_map
  SOURCES control_surface.cpp normal_volume.cpp displacement_image.cpp map_scan.cpp
          residual_layer.cpp vector_displacement.cpp
  DEPS scanrig_mesh scanrig_settings
  PRIVATE_DEPS spdlog::spdlog Threads::Threads)

# Displacement images as files (16-bit PNG, float EXR) through the imageio plug-in.
scanrig_library(scanrig_map_image_io
  SOURCES image_io.cpp
  DEPS scanrig_map
  PRIVATE_DEPS scanrig_imageio)
