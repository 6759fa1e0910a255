// The structure file's matio plumbing (structure_file_internal.h): the
// session every read and write holds, matio's error messages, and how a
// matio variable is described in ours.

#include <hdf5.h>

#include "core/io/structure_file_internal.h"

namespace stun::structure_file {
namespace {

// The first error matio reported on this thread since the session began.
thread_local std::string t_matio_message;

void capture_matio_log(int level, char* message) {
  if ((level & (MATIO_LOG_LEVEL_ERROR | MATIO_LOG_LEVEL_CRITICAL)) && message &&
      t_matio_message.empty()) {
    t_matio_message = message;
  }
}

}  // namespace

MatioSession::MatioSession() : lock_(mutex()) {
  // quiet_ saved HDF5's handler first: matio's log setup also replaces it.
  static std::once_flag once;
  std::call_once(once, [] { Mat_LogInitFunc("stun", &capture_matio_log); });
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  t_matio_message.clear();
}

std::mutex& MatioSession::mutex() {
  static std::mutex m;
  return m;
}

// " (matio: ...)" when matio said why, else "".
std::string matio_reason() {
  std::string message = t_matio_message;
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  const size_t newline = message.find('\n');
  if (newline != std::string::npos) message = message.substr(0, newline);
  return message.empty() ? "" : " (matio: " + message + ")";
}

std::string dims_string(const matvar_t* v) {
  std::string out;
  for (int i = 0; i < v->rank; ++i) out += (i ? "x" : "") + std::to_string(v->dims[i]);
  return out.empty() ? "0x0" : out;
}

const char* class_name(const matvar_t* v) {
  switch (v->class_type) {
    case MAT_C_EMPTY:
      return "empty";
    case MAT_C_CELL:
      return "cell";
    case MAT_C_STRUCT:
      return "struct";
    case MAT_C_OBJECT:
      return "object";
    case MAT_C_CHAR:
      return "char";
    case MAT_C_SPARSE:
      return "sparse";
    case MAT_C_DOUBLE:
      return "double";
    case MAT_C_SINGLE:
      return "single";
    case MAT_C_INT8:
      return "int8";
    case MAT_C_UINT8:
      return "uint8";
    case MAT_C_INT16:
      return "int16";
    case MAT_C_UINT16:
      return "uint16";
    case MAT_C_INT32:
      return "int32";
    case MAT_C_UINT32:
      return "uint32";
    case MAT_C_INT64:
      return "int64";
    case MAT_C_UINT64:
      return "uint64";
    case MAT_C_FUNCTION:
      return "function";
    default:
      return "opaque";
  }
}

std::string describe(const matvar_t* v) { return dims_string(v) + " " + class_name(v); }

size_t numel(const matvar_t* v) {
  size_t n = 1;
  for (int i = 0; i < v->rank; ++i) {
    if (__builtin_mul_overflow(n, v->dims[i], &n)) return SIZE_MAX;
  }
  return v->rank > 0 ? n : 0;
}

bool is_vector(const matvar_t* v) { return v->rank == 2 && (v->dims[0] <= 1 || v->dims[1] <= 1); }

}  // namespace stun::structure_file
