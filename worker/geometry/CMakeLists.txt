# The pipeline library: plain C++ over plain data. No gRPC, no protobuf.
# One static library per module (scanrig_<module>); a module lists the modules it builds on.
# Includes are by path from this folder: #include "mesh/triangle_mesh.h".
set(SCANRIG_GEOMETRY_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(core)         # error model, small vectors, logging, stop tokens
add_subdirectory(mesh)         # mesh and point-cloud types, topology, subdivision, sampling
add_subdirectory(io)           # Draco, PLY, OBJ readers and writers with validation
add_subdirectory(imageio)      # image files via an OpenImageIO plug-in loaded on first use
add_subdirectory(model)        # skeleton, skinning, landmarks, templates (mannequin, makehuman)
add_subdirectory(synth)        # synthetic subjects with ground truth
add_subdirectory(register)     # paper section 3: pose, lengths and face from landmarks
add_subdirectory(fit)          # paper section 4: shape-constrained deformable model, RPM
add_subdirectory(map)          # paper section 5: normal-volume mapping, displacement image
add_subdirectory(reconstruct)  # paper section 5 end: levels 0-4 and adaptive subdivision
add_subdirectory(metrics)      # paper section 6.1: Metro-style surface distances
add_subdirectory(render)       # headless software rasteriser: report pictures (PNG)
add_subdirectory(animate)      # paper section 6.2: BVH motion capture, glTF export
add_subdirectory(pipeline)     # the stages chained: what `scanrig run` and the worker execute
