# Programs for people and tests. Each tool keeps its own folder.
# POSIX/GNU interfaces (openpty, timerfd, signalfd, SocketCAN, M_PI) for this folder's targets.
add_compile_definitions(_GNU_SOURCE)
add_subdirectory(common)
add_subdirectory(predict)
foreach(dir solve study sim bridge sim-ndi sim-can watch command)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# Pose planning (issue 12).
add_subdirectory(plan)
