# Examples that build with the project. examples/python/ needs no build.
add_subdirectory(cyclone)
# The C++ example of docs/use-it-from.md (needs the learner for the policy).
if(TARGET navsafe_agent)
  add_subdirectory(cpp)
endif()
