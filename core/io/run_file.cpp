#include "core/io/run_file.h"

#include <algorithm>
#include <new>
#include <set>
#include <stdexcept>

#include "core/io/run_file_internal.h"
#include "core/io/run_file_stream.h"
#include "core/util/error.h"
#include "core/util/isolated.h"

// The run file: the public functions. Its checks, writer and reader are in
// run_file_checks.cpp, run_file_writer.cpp and run_file_reader.cpp.

namespace stun {
namespace fs = std::filesystem;
using namespace run_file;

const MethodRecord* RunFile::find_method(const std::string& name) const {
  for (const MethodRecord& m : methods) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

const VerificationRecord* RunFile::find_verification(const std::string& method) const {
  for (const VerificationRecord& v : verification) {
    if (v.method == method) return &v;
  }
  return nullptr;
}

int64_t VerificationRecord::missing() const {
  return int64_t(std::count(inliers.data.begin(), inliers.data.end(), int64_t(-1)));
}

void validate_run(const RunFile& run, const std::string& what) {
  check_dataset(run, what);
  const int64_t ndb = run.dataset.num_db();
  const int64_t nq = run.dataset.num_queries();
  check_positives(run.positives, nq, ndb, what);
  std::set<std::string> names;
  for (const MethodRecord& m : run.methods) {
    if (!valid_link_name(m.name)) {
      throw StunError(what + ": method name '" + m.name + "' is empty, '.' or contains '/'");
    }
    if (!names.insert(m.name).second) {
      throw StunError(what + ": method '" + m.name + "' appears twice");
    }
    check_method(m, nq, ndb, what);
  }
  for (const MethodRecord& m : run.methods) {
    if (m.is_derived() && !run.find_method(m.base)) {
      throw StunError(what + ": derived method '" + m.name + "' names base method '" + m.base +
                      "', which the run does not hold");
    }
  }
  names.clear();
  for (const TrainingCurves& t : run.training) {
    if (!valid_link_name(t.name)) {
      throw StunError(what + ": training name '" + t.name + "' is empty, '.' or contains '/'");
    }
    if (!names.insert(t.name).second) {
      throw StunError(what + ": training curves '" + t.name + "' appear twice");
    }
    check_training(t, what);
  }
  names.clear();
  for (const VerificationRecord& v : run.verification) {
    if (!names.insert(v.method).second)
      throw StunError(what + ": /verification/" + v.method + " appears twice");
    const MethodRecord* m = run.find_method(v.method);
    check_verification(v, m, m ? m->retrieval.k() : 0, nq, what);
  }
}

void write_run_file(const fs::path& path, const RunFile& run) {
  const std::string what = path.string();
  validate_run(run, what);
  check_all_text(run, what);
  for (const MethodRecord& m : run.methods) {
    if (!m.is_derived() && descriptors_absent(m)) {
      throw StunError(what + ": " + method_path(m) +
                      " has no descriptors loaded (read with load_descriptors = false), so it "
                      "cannot be written");
    }
  }
  RunFileStream out(path, run, RunFileStream::Values::kChecked);
  for (const MethodRecord& m : run.methods) {
    if (m.is_derived()) continue;  // recomputed on opening, never stored
    MethodRecord shape = without_arrays(m);
    shape.dim = m.q_mu.cols;
    shape.sigma_dim = m.q_sigma_sq.cols;
    const int i = out.add_method(shape, m.retrieval.k(), m.db_sigma_sq.cols > 0);
    out.write_database(i, m.db_mu, m.db_sigma_sq);
    out.write_queries(i, m.q_mu, m.q_sigma_sq);
    out.write_retrieval(i, m.retrieval);
  }
  for (const VerificationRecord& v : run.verification) out.write_verification(v);
  out.commit(run.training);
}

RunFile read_run_file(const fs::path& path, const RunReadOptions& opt) {
  hdf5::QuietHdf5 quiet;
  try {
    // First in a child process: every object and attribute, the retrieval
    // and positives (the descriptors are contiguous raw data, without any
    // index HDF5 could trip on). A crash inside HDF5 stays in the child.
    IsolationLimits limits;
    limits.seconds = 60;  // a damaged file can send HDF5 into an endless loop
    run_isolated(
        path.string(), "the HDF5 library",
        [&] {
          RunReadOptions shapes;
          shapes.load_descriptors = false;
          (void)read_run(path, shapes);
        },
        limits);
    return read_run(path, opt);
  } catch (const std::bad_alloc&) {
    throw StunError(path.string() + ": damaged (an array is too large to load)");
  } catch (const std::length_error&) {
    throw StunError(path.string() + ": damaged (an array is too large to load)");
  }
}

bool is_run_file(const fs::path& path) {
  try {
    hdf5::QuietHdf5 quiet;
    IsolationLimits limits;
    limits.seconds = 20;  // one attribute: a second at most unless HDF5 loops
    run_isolated(
        path.string(), "the HDF5 library", [&] { check_run_format(path); }, limits);
    check_run_format(path);
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace stun
