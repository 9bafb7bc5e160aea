# One folder per pipeline stage (DESIGN §3); a stage links only the stages before it and common.
add_subdirectory(common)
add_subdirectory(camera)
add_subdirectory(cloud)
add_subdirectory(fixtures)  # test and demo fixtures on camera and cloud
add_subdirectory(stereo)
add_subdirectory(selection)
add_subdirectory(tracking)  # follows a drawn area through the image stream
add_subdirectory(pointer)
add_subdirectory(proximity)
add_subdirectory(surface)  # its Poisson solver uses proximity's k nearest neighbours
add_subdirectory(constraint)
add_subdirectory(haptics)
add_subdirectory(render)
add_subdirectory(console)
add_subdirectory(sim)
add_subdirectory(study)
