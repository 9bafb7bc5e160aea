# One folder per pipeline stage (DESIGN §3); a stage links only the stages before it and common.
add_subdirectory(common)
add_subdirectory(camera)
add_subdirectory(cloud)
add_subdirectory(selection)
add_subdirectory(pointer)
add_subdirectory(proximity)
add_subdirectory(render)
add_subdirectory(sim)
