# Shared by the message packages here: build their typesupport against the ROS 2 Jazzy wheels
# from PyPI (a venv as the install prefix, see build.sh).
#
# The wheels' exported CMake targets carry the include paths of the machine that built them
# (/opt/python/cp311-cp311/...); they are redirected to this interpreter's Python and NumPy
# headers, in this build only (nothing installed is edited).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)

function(sracomp_fix_wheel_include_dirs)
  get_property(targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(dirs AND dirs MATCHES "/opt/python/cp3[0-9]+-cp3[0-9]+/")
      string(REGEX REPLACE "/opt/python/cp3[0-9]+-cp3[0-9]+/include/python3\\.[0-9]+"
             "${Python3_INCLUDE_DIRS}" dirs "${dirs}")
      string(REGEX REPLACE
             "/opt/python/cp3[0-9]+-cp3[0-9]+/lib/python3\\.[0-9]+/site-packages/numpy/_core/include"
             "${Python3_NumPy_INCLUDE_DIRS}" dirs "${dirs}")
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${dirs}")
    endif()
  endforeach()
endfunction()
