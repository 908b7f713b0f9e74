# Run after fastddsgen on protocol.cxx (cmake -DFILE=... -P): fastddsgen 2.3
# deserialises a sequence of strings by resizing the vector to the length
# read from the wire *before* reading its elements, so one sample that says
# 100 million class names made every ServerStatus reader allocate gigabytes
# (found by tests/fuzz/samples_fuzz). A length above the protocol's largest
# bound (BOUND_BATCH_FLOATS, 262144) now throws NotEnoughMemoryException,
# which the generated code and SafeType turn into a rejected sample. Fails
# the build if the pattern is gone (a fastddsgen that changed its output
# must be looked at again).
cmake_policy(SET CMP0007 NEW)
file(READ "${FILE}" text)
string(REGEX MATCHALL "dcdr >> sequence_size;\n[ ]*m_[a-z_]+\\.resize\\(sequence_size\\);" found
       "${text}")
list(LENGTH found n)
if(n EQUAL 0)
  if(text MATCHES "navsafe: sequence length")
    return()  # already patched
  endif()
  message(FATAL_ERROR "${FILE}: no sequence resize to bound; check fastddsgen's output")
endif()
string(REGEX REPLACE
       "dcdr >> sequence_size;\n([ ]*)(m_[a-z_]+)\\.resize\\(sequence_size\\);"
       "dcdr >> sequence_size;\n\\1if (sequence_size > 262144u) throw eprosima::fastcdr::exception::NotEnoughMemoryException(\"navsafe: sequence length beyond every bound of the protocol\");\n\\1\\2.resize(sequence_size);"
       text "${text}")
string(REPLACE "#include <fastcdr/exceptions/BadParamException.h>"
       "#include <fastcdr/exceptions/BadParamException.h>\n#include <fastcdr/exceptions/NotEnoughMemoryException.h>"
       text "${text}")
file(WRITE "${FILE}" "${text}")
