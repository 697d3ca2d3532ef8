# vkc-gym's compiled controller core (controller._core): built by setup.py (setuptools) when the package is installed.
# Everything it needs comes from wheels already in the environment, nothing is downloaded at build time:
#   - Pinocchio's C++ headers and CMake config from the `pin` wheel (site-packages/cmeel.prefix; its config also
#     needs the `cmeel-eigen` and `cmeel-urdfdom-headers` wheels). Only header templates are used (forward
#     kinematics, joint and frame Jacobians): the extension links no Pinocchio library.
#   - OSQP's own C sources as shipped in the `osqp` wheel (osqp/codegen/codegen_src), compiled into the extension
#     with a small shim (native/osqp_shim: the AMD ordering and polishing entry points the wheel leaves out).
#   - eiquadprog's header-only fixed-size solver (eiquadprog-rt.hpp) from the `eiquadprog` wheel (cmeel.prefix, found
#     through its CMake config as Pinocchio's): ControllerConfig.qp_solver = "eiquadprog". Optional: without it the
#     core is built with OSQP only (controller._core.QP_SOLVERS says which).
#   - nanobind for the binding.
# Without a C/C++ compiler or without these the build is skipped with a warning: the package still installs and the
# controller runs its Python backend (controller.native.BACKEND says which).
cmake_minimum_required(VERSION 3.18)
project(vkc_gym_core LANGUAGES NONE)

include(CheckLanguage)
check_language(C)
check_language(CXX)
if(NOT CMAKE_C_COMPILER OR NOT CMAKE_CXX_COMPILER)
  message(WARNING "vkc-gym: no C/C++ compiler found; the compiled controller core is not built "
                  "(the controller runs its Python backend). Install g++ (make sysdeps) and reinstall.")
  return()
endif()
enable_language(C CXX)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

function(vkc_python_value out code)
  execute_process(COMMAND "${Python_EXECUTABLE}" -c "${code}" OUTPUT_VARIABLE value RESULT_VARIABLE rc
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(rc EQUAL 0)
    set(${out} "${value}" PARENT_SCOPE)
  else()
    set(${out} "" PARENT_SCOPE)
  endif()
endfunction()

vkc_python_value(CMEEL_PREFIX "import cmeel, os; print(os.path.join(os.path.dirname(os.path.dirname(cmeel.__file__)), 'cmeel.prefix'))")
vkc_python_value(OSQP_CODEGEN_SRC "import osqp, os; print(os.path.join(os.path.dirname(osqp.__file__), 'codegen', 'codegen_src'))")
vkc_python_value(NANOBIND_DIR "import nanobind; print(nanobind.cmake_dir())")

set(_missing "")
if(NOT CMEEL_PREFIX OR NOT EXISTS "${CMEEL_PREFIX}/lib/cmake/pinocchio")
  list(APPEND _missing "Pinocchio's CMake config (the pin wheel's cmeel.prefix)")
else()
  list(PREPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}")
  find_package(pinocchio CONFIG QUIET)
  if(NOT TARGET pinocchio::pinocchio_headers)
    list(APPEND _missing "pinocchio::pinocchio_headers (pip install cmeel-eigen cmeel-urdfdom-headers)")
  endif()
endif()
if(NOT OSQP_CODEGEN_SRC OR NOT EXISTS "${OSQP_CODEGEN_SRC}/src/osqp_api.c")
  list(APPEND _missing "OSQP's C sources (the osqp wheel's osqp/codegen/codegen_src)")
endif()
if(NOT NANOBIND_DIR)
  list(APPEND _missing "nanobind")
endif()
if(_missing)
  message(WARNING "vkc-gym: the compiled controller core is not built, missing: ${_missing}. "
                  "The controller runs its Python backend.")
  return()
endif()

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# OSQP: its C sources from the wheel, the full (set-up capable) API, built-in algebra, int indices
file(GLOB OSQP_SOURCES "${OSQP_CODEGEN_SRC}/src/*.c")
add_library(vkc_osqp STATIC ${OSQP_SOURCES} native/osqp_shim/amd_order.c native/osqp_shim/polish.c)
target_include_directories(vkc_osqp PUBLIC native/osqp_shim "${OSQP_CODEGEN_SRC}/inc/public"
                                   PRIVATE "${OSQP_CODEGEN_SRC}/inc/private")
target_compile_options(vkc_osqp PRIVATE -O3 -ffp-contract=off -w)

find_package(nanobind CONFIG REQUIRED PATHS "${NANOBIND_DIR}" NO_DEFAULT_PATH)
nanobind_add_module(_core NB_STATIC native/bindings.cpp)
# the core is header-only (native/*.hpp: rotations, kinematics, manipulability, rows, qp, core); bindings.cpp exposes it
target_include_directories(_core PRIVATE native)
# header templates only: include paths and definitions of pinocchio_headers (Eigen, Boost), no library linked
get_target_property(_pin_inc pinocchio::pinocchio_headers INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(_pin_def pinocchio::pinocchio_headers INTERFACE_COMPILE_DEFINITIONS)
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(_core SYSTEM PRIVATE ${_pin_inc} ${_eigen_inc})
target_compile_definitions(_core PRIVATE ${_pin_def})
target_compile_features(_core PRIVATE cxx_std_17)
# -O2, no FMA contraction: the same arithmetic as the Python path (tested to 1e-9)
target_compile_options(_core PRIVATE -O2 -ffp-contract=off)
target_link_libraries(_core PRIVATE vkc_osqp)
# eiquadprog-rt: header only (its include path, no library linked), optional
find_package(eiquadprog CONFIG QUIET)
if(TARGET eiquadprog::eiquadprog)
  get_target_property(_eiq_inc eiquadprog::eiquadprog INTERFACE_INCLUDE_DIRECTORIES)
endif()
if(_eiq_inc)
  find_path(VKC_EIQUADPROG_INCLUDE eiquadprog/eiquadprog-rt.hpp HINTS ${_eiq_inc} NO_DEFAULT_PATH)
endif()
if(VKC_EIQUADPROG_INCLUDE)
  target_include_directories(_core SYSTEM PRIVATE "${VKC_EIQUADPROG_INCLUDE}")
  target_compile_definitions(_core PRIVATE VKC_HAVE_EIQUADPROG)
else()
  message(WARNING "vkc-gym: eiquadprog's headers were not found (pip install eiquadprog); the compiled core is "
                  "built with OSQP only (ControllerConfig.qp_solver='eiquadprog' is refused)")
endif()

# setup.py says where the extension goes (the source tree's controller/ for an editable install)
if(VKC_CORE_OUTPUT_DIR)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${VKC_CORE_OUTPUT_DIR}")
endif()
