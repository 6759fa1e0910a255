#include "core/io/run_file_rows.h"

#include <algorithm>

#include "core/io/hdf5_util.h"
#include "core/io/run_file.h"
#include "core/io/run_file_internal.h"
#include "core/io/run_file_stream.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
using namespace hdf5;

struct RunFileRows::Impl {
  std::string what;
  Hid file;

  [[noreturn]] void fail(const std::string& msg) const { throw StunError(what + ": " + msg); }
};

RunFileRows::RunFileRows(const fs::path& path) : impl_(std::make_unique<Impl>()) {
  const QuietHdf5 quiet;
  impl_->what = path.string();
  if (H5Fis_hdf5(path.c_str()) <= 0) impl_->fail("not an HDF5 file (or damaged)");
  impl_->file = Hid(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!impl_->file) impl_->fail(with_detail("not an HDF5 file (or damaged)"));
}

RunFileRows::~RunFileRows() = default;

bool RunFileRows::has(const std::string& method, const std::string& array) const {
  const QuietHdf5 quiet;
  const std::string path = "/methods/" + method + "/" + array;
  // Each link of the path in turn: H5Lexists fails on a missing parent.
  std::string prefix;
  for (const std::string& part : {std::string("methods"), method, array}) {
    prefix += "/" + part;
    const htri_t e = H5Lexists(impl_->file.get(), prefix.c_str(), H5P_DEFAULT);
    if (e < 0) impl_->fail(with_detail("cannot read " + prefix));
    if (e == 0) return false;
  }
  return true;
}

MatrixF RunFileRows::read(const std::string& method, const std::string& array, int64_t first,
                          int64_t rows) const {
  const QuietHdf5 quiet;
  const std::string path = "/methods/" + method + "/" + array;
  if (!has(method, array)) impl_->fail(path + " is missing");
  Hid ds(H5Dopen2(impl_->file.get(), path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds) impl_->fail(with_detail("cannot open " + path));
  Hid type(H5Dget_type(ds.get()), H5Tclose);
  if (!type || H5Tget_class(type.get()) != H5T_FLOAT)
    impl_->fail(path + " is not an array of floating-point numbers");
  Hid space(H5Dget_space(ds.get()), H5Sclose);
  hsize_t dims[2] = {0, 0};
  if (!space || H5Sget_simple_extent_ndims(space.get()) != 2 ||
      H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0)
    impl_->fail(path + " is not a 2-D array");
  if (first < 0 || rows < 0 || hsize_t(first) + hsize_t(rows) > dims[0])
    impl_->fail(path + " has " + std::to_string(dims[0]) + " rows; rows " + std::to_string(first) +
                ".." + std::to_string(first + rows) + " asked for");
  MatrixF out = MatrixF::uninitialized(rows, int64_t(dims[1]));
  if (rows == 0 || dims[1] == 0) return out;
  const hsize_t start[2] = {hsize_t(first), 0}, count[2] = {hsize_t(rows), dims[1]};
  Hid mem(H5Screate_simple(2, count, nullptr), H5Sclose);
  if (!mem ||
      H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
      H5Dread(ds.get(), H5T_NATIVE_FLOAT, mem.get(), space.get(), H5P_DEFAULT, out.data.data()) < 0)
    impl_->fail(with_detail("cannot read rows " + std::to_string(first) + ".." +
                            std::to_string(first + rows) + " of " + path));
  return out;
}

}  // namespace stun

namespace stun {

void copy_stored_methods(RunFileStream& stream, const RunFile& base, const fs::path& from,
                         int64_t block_rows, const JobContext& ctx) {
  const RunFileRows rows(from);
  const int64_t nq = base.dataset.num_queries(), ndb = base.dataset.num_db();
  const MatrixF none;
  constexpr int64_t kBlockBytes = int64_t(64) << 20;
  for (const MethodRecord& m : base.methods) {
    if (m.is_derived()) continue;  // recomputed on opening, never stored
    const bool db_variances = m.sigma_dim > 0 && rows.has(m.name, "db_sigma_sq");
    const int id = stream.add_method(m, m.retrieval.k(), db_variances);
    const int64_t block = block_rows > 0
                              ? block_rows
                              : std::max<int64_t>(1, kBlockBytes / (4 * (m.dim + m.sigma_dim)));
    for (int64_t first = 0; first < nq; first += block) {
      ctx.check_stop();
      const int64_t n = std::min(block, nq - first);
      stream.write_queries(id, rows.read(m.name, "q_mu", first, n),
                           m.sigma_dim > 0 ? rows.read(m.name, "q_sigma_sq", first, n) : none);
    }
    for (int64_t first = 0; first < ndb; first += block) {
      ctx.check_stop();
      ctx.report(m.name + " copied", double(first), double(ndb));
      const int64_t n = std::min(block, ndb - first);
      stream.write_database(id, rows.read(m.name, "db_mu", first, n),
                            db_variances ? rows.read(m.name, "db_sigma_sq", first, n) : none);
    }
    stream.write_retrieval(id, m.retrieval);
  }
}

void store_verification(const fs::path& path, const VerificationRecord& v, const JobContext& ctx) {
  RunFile run = read_run_file(path, RunReadOptions(false));
  auto& list = run.verification;
  list.erase(std::remove_if(list.begin(), list.end(),
                            [&](const VerificationRecord& o) { return o.method == v.method; }),
             list.end());
  list.push_back(v);
  // Checked before the copy starts: a mismatch would otherwise show only
  // once every method is copied.
  const MethodRecord* m = run.find_method(v.method);
  run_file::check_verification(v, m, m ? m->retrieval.k() : 0, run.dataset.num_queries(),
                               path.string());
  RunFileStream stream(path, run, RunFileStream::Values::kChecked);
  copy_stored_methods(stream, run, path, 0, ctx);
  for (const VerificationRecord& r : run.verification) stream.write_verification(r);
  ctx.check_stop();
  stream.commit(run.training);
}

}  // namespace stun
