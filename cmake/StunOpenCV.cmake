# Debian ships OpenCVConfig.cmake only in the umbrella libopencv-dev, which
# pulls in every module (VTK included). We need five modules, installed as
# libopencv-{core,imgproc,imgcodecs,features2d,calib3d}-dev, so we define
# their targets here.

find_path(STUN_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs flann features2d calib3d)
  find_library(STUN_OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
  if(NOT TARGET opencv_${module})
    add_library(opencv_${module} UNKNOWN IMPORTED)
    set_target_properties(opencv_${module} PROPERTIES
      IMPORTED_LOCATION "${STUN_OPENCV_${module}_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${STUN_OPENCV_INCLUDE_DIR}")
  endif()
endforeach()
set_property(TARGET opencv_imgproc APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
set_property(TARGET opencv_imgcodecs APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_imgproc opencv_core)
set_property(TARGET opencv_flann APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_core)
set_property(TARGET opencv_features2d APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_flann opencv_imgproc
                                                                           opencv_core)
set_property(TARGET opencv_calib3d APPEND PROPERTY INTERFACE_LINK_LIBRARIES opencv_features2d opencv_flann
                                                                        opencv_imgproc opencv_core)
