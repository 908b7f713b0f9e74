# Examples that build with the project. examples/python/ needs no build.
add_subdirectory(cyclone)
