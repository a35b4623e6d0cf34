# Module render: a headless software rasteriser (z-buffer, flat / Lambert / unlit shading,
# orthographic and perspective cameras) writing PNGs for the export stage's preview pictures.
# PNG files go through the imageio plug-in (png_io.cpp).
scanrig_library(scanrig_render
  SOURCES render.cpp png_io.cpp
  DEPS scanrig_core
  PRIVATE_DEPS absl::strings scanrig_imageio)
