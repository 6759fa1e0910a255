// Run files written piece by piece (RunFileStream, what `stun embed` uses):
// the same file as write_run_file, whatever the blocks; nothing at the
// target until commit(); no file that looks complete after an error, an
// abandoned stream or a killed writer; and clear errors for blocks that do
// not fit.

#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <QDir>
#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <filesystem>
#include <vector>

#include "core/io/run_file.h"
#include "core/io/run_file_stream.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "tests/support/expect_error.h"
#include "tests/support/sample_run.h"

using namespace stun;
using namespace stun::testing;
namespace fs = std::filesystem;

namespace {

MatrixF rows_of(const MatrixF& m, int64_t r0, int64_t r1) {
  MatrixF b(r1 - r0, m.cols);
  std::copy(m.row(r0), m.row(r0) + (r1 - r0) * m.cols, b.data.begin());
  return b;
}

MethodRecord shapes_of(const MethodRecord& m) {
  MethodRecord s = m;
  s.db_mu = s.q_mu = s.db_sigma_sq = s.q_sigma_sq = MatrixF();
  s.retrieval = Retrieval();
  s.dim = m.q_mu.cols;
  s.sigma_dim = m.q_sigma_sq.cols;
  return s;
}

// Streams `run` with the database cut at `cuts`; commits unless told not to.
void stream_run(RunFileStream& out, const RunFile& run, const std::vector<int64_t>& cuts) {
  for (const MethodRecord& m : run.methods) {
    const int i = out.add_method(shapes_of(m), m.retrieval.k(), m.db_sigma_sq.cols > 0);
    out.write_queries(i, m.q_mu, m.q_sigma_sq);
    int64_t r0 = 0;
    for (int64_t r1 : cuts) {
      const MatrixF s = m.db_sigma_sq.cols > 0 ? rows_of(m.db_sigma_sq, r0, r1) : MatrixF();
      out.write_database(i, rows_of(m.db_mu, r0, r1), s);
      QCOMPARE(out.database_rows_written(i), r1);
      r0 = r1;
    }
    out.write_retrieval(i, m.retrieval);
  }
}

QStringList entries(const fs::path& dir) {
  return QDir(QString::fromStdString(dir.string()))
      .entryList(QDir::AllEntries | QDir::Hidden | QDir::NoDotAndDotDot);
}

}  // namespace

class RunFileStreamTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;

  // A fresh, empty folder per test.
  fs::path folder(const char* name) {
    const fs::path p = fs::path(dir_.path().toStdString()) / name;
    fs::create_directories(p);
    return p;
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    QVERIFY(H5open() >= 0);
  }

  // Every test, including the failing ones, closes what it opens.
  void cleanup() { QCOMPARE(int64_t(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL)), int64_t(0)); }

  void streamedRunEqualsTheWrittenOne() {
    const RunFile run = make_run();
    const fs::path dir = folder("same");
    for (const std::vector<int64_t>& cuts :
         {std::vector<int64_t>{40}, {1, 14, 40}, {39, 40}, {5, 10, 15, 20, 25, 30, 35, 40}}) {
      const fs::path p = dir / "streamed.h5";
      fs::remove(p);
      {
        RunFileStream out(p, run);
        stream_run(out, run, cuts);
        QVERIFY(!fs::exists(p));  // nothing at the target before commit()
        out.commit(run.training);
      }
      QVERIFY(is_run_file(p));
      compare_runs(read_run_file(p), run, true);
      if (QTest::currentTestFailed()) return;
    }
    QCOMPARE(entries(dir), QStringList{"streamed.h5"});
  }

  void abandonedStreamLeavesNothing() {
    const RunFile run = make_run();
    const fs::path dir = folder("abandoned");
    const fs::path p = dir / "run.h5";
    {
      RunFileStream out(p, run);
      const int i = out.add_method(shapes_of(run.methods[1]), 5);
      out.write_queries(i, run.methods[1].q_mu, run.methods[1].q_sigma_sq);
      out.write_database(i, rows_of(run.methods[1].db_mu, 0, 10),
                         rows_of(run.methods[1].db_sigma_sq, 0, 10));
      QCOMPARE(entries(dir).size(), qsizetype(1));  // the temporary, beside the target
      QVERIFY(entries(dir).front().startsWith(".run.h5.tmp-"));
    }
    QVERIFY(entries(dir).isEmpty());
    // An earlier file at the target stays as it was.
    write_run_file(p, run);
    const auto size = fs::file_size(p);
    { RunFileStream out(p, make_run(40, 12, 8)); }
    QCOMPARE(fs::file_size(p), size);
    compare_runs(read_run_file(p), run, true);
  }

  void incompleteRunIsNotCommitted() {
    const RunFile run = make_run();
    const fs::path dir = folder("incomplete");
    const fs::path p = dir / "run.h5";
    {
      RunFileStream out(p, run);
      const MethodRecord& m = run.methods[0];
      const int i = out.add_method(shapes_of(m), 5, false);
      out.write_queries(i, m.q_mu, MatrixF());
      out.write_database(i, rows_of(m.db_mu, 0, 13), MatrixF());
      out.write_retrieval(i, m.retrieval);
      EXPECT_STUN_ERROR_AT(out.commit({}), p.string(), "/methods/teacher/db_mu has 13 of its 40");
    }
    {
      RunFileStream out(p, run);
      const MethodRecord& m = run.methods[0];
      const int i = out.add_method(shapes_of(m), 5, false);
      out.write_queries(i, m.q_mu, MatrixF());
      out.write_database(i, m.db_mu, MatrixF());
      EXPECT_STUN_ERROR_AT(out.commit({}), p.string(), "/methods/teacher has no retrieval");
    }
    QVERIFY(entries(dir).isEmpty());
  }

  // A killed writer runs no destructor: its temporary stays, and is neither
  // at the target nor taken for a run; the next write to the folder
  // removes it.
  void killedWriterLeavesNoRun() {
    const RunFile run = make_run();
    const fs::path dir = folder("killed");
    const fs::path p = dir / "run.h5";
    const pid_t child = fork();
    QVERIFY(child >= 0);
    if (child == 0) {
      RunFileStream* out = new RunFileStream(p, run);  // never destroyed
      const int i = out->add_method(shapes_of(run.methods[0]), 5, false);
      out->write_queries(i, run.methods[0].q_mu, MatrixF());
      out->write_database(i, rows_of(run.methods[0].db_mu, 0, 20), MatrixF());
      _exit(0);
    }
    int status = 0;
    QCOMPARE(waitpid(child, &status, 0), child);
    QVERIFY(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    QVERIFY(!fs::exists(p));
    const QStringList left = entries(dir);
    QCOMPARE(left.size(), qsizetype(1));
    const fs::path tmp = dir / left.front().toStdString();
    QVERIFY(!is_run_file(tmp));
    EXPECT_STUN_ERROR_AT(read_run_file(tmp), tmp.string(), "an unfinished run file");
    QCOMPARE(remove_stale_temporaries(dir), 1);
    QVERIFY(entries(dir).isEmpty());
  }

  void blocksThatDoNotFitAreNamed() {
    const RunFile run = make_run();
    const fs::path dir = folder("misfit");
    const fs::path p = dir / "run.h5";
    const MethodRecord& m = run.methods[1];
    RunFileStream out(p, run);
    const int i = out.add_method(shapes_of(m), 5);
    EXPECT_STUN_ERROR_AT(out.write_queries(i, rows_of(m.q_mu, 0, 11), m.q_sigma_sq), p.string(),
                         "/methods/stun/q_sigma_sq gets 12 rows beside 11 rows of descriptors");
    // The queries in two blocks; a third that overruns them is refused.
    out.write_queries(i, rows_of(m.q_mu, 0, 5), rows_of(m.q_sigma_sq, 0, 5));
    EXPECT_STUN_ERROR_AT(out.write_queries(i, m.q_mu, m.q_sigma_sq), p.string(),
                         "/methods/stun/q_mu gets a block of shape 12x16 after 5 of its 12 rows");
    out.write_queries(i, rows_of(m.q_mu, 5, 12), rows_of(m.q_sigma_sq, 5, 12));
    out.write_database(i, rows_of(m.db_mu, 0, 30), rows_of(m.db_sigma_sq, 0, 30));
    EXPECT_STUN_ERROR_AT(
        out.write_database(i, rows_of(m.db_mu, 0, 11), rows_of(m.db_sigma_sq, 0, 11)), p.string(),
        "after 30 of its 40 rows");
    EXPECT_STUN_ERROR_AT(
        out.write_database(i, rows_of(m.db_mu, 0, 5), rows_of(m.db_sigma_sq, 0, 4)), p.string(),
        "/methods/stun/db_sigma_sq gets 4 rows beside 5");
    // Values are checked with their row in the whole array.
    MatrixF bad = rows_of(m.db_mu, 30, 40);
    bad(2, 3) = NAN;
    EXPECT_STUN_ERROR_AT(out.write_database(i, bad, rows_of(m.db_sigma_sq, 30, 40)), p.string(),
                         "/methods/stun/db_mu[32][3] is not finite");
    MatrixF negative = rows_of(m.db_sigma_sq, 30, 40);
    negative(9, 0) = -1.0f;
    EXPECT_STUN_ERROR_AT(out.write_database(i, rows_of(m.db_mu, 30, 40), negative), p.string(),
                         "/methods/stun/db_sigma_sq[39][0] is -1: a variance cannot be negative");
    EXPECT_STUN_ERROR_AT(out.add_method(shapes_of(m), 5), p.string(), "'stun' appears twice");
    MethodRecord odd = shapes_of(m);
    odd.name = "odd";
    odd.kind = "magic";
    EXPECT_STUN_ERROR_AT(out.add_method(odd, 5), p.string(), "kind 'magic'");
    odd.kind = "stun";
    EXPECT_STUN_ERROR_AT(out.add_method(odd, 41), p.string(), "retrieval depth 41");
    Retrieval r = m.retrieval;
    r.preds(3, 1) = 40;
    EXPECT_STUN_ERROR_AT(out.write_retrieval(i, r), p.string(), "/methods/stun/preds[3][1] = 40");
    // A teacher stores no variances.
    const int t = out.add_method(shapes_of(run.methods[0]), 5, false);
    EXPECT_STUN_ERROR_AT(out.write_queries(t, run.methods[0].q_mu, m.q_sigma_sq), p.string(),
                         "is not stored by this method");
    // Nq x 0, as a run read with Ds = 0 holds, is nothing to store.
    out.write_queries(t, run.methods[0].q_mu, MatrixF(12, 0));
  }

  void missingFolderIsNamed() {
    const fs::path p = fs::path(dir_.path().toStdString()) / "no_such_folder" / "run.h5";
    EXPECT_STUN_ERROR_AT((void)RunFileStream(p, make_run()), p.string(), "does not exist");
  }
};

QTEST_APPLESS_MAIN(RunFileStreamTest)
#include "run_file_stream_test.moc"
