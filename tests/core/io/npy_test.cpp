// .npy arrays (docs/formats.md "Descriptors from other tools (.npy)"): writer round trips,
// hand-made files of every accepted variant, damaged and unsupported files,
// and a cross-check against numpy itself.

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "core/io/npy.h"
#include "core/util/error.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

template <class T>
std::string raw_bytes(const std::vector<T>& values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

// A .npy file byte by byte. `align` pads the header as numpy does (64 for
// current numpy, 16 for old versions, 0 for none at all).
std::string npy_bytes(int major, int minor, std::string dict, const std::string& data,
                      size_t align = 64) {
  const size_t length_bytes = major == 1 ? 2 : 4;
  const size_t unpadded = 8 + length_bytes + dict.size() + 1;
  if (align > 0) dict.append((align - unpadded % align) % align, ' ');
  dict += '\n';
  std::string out("\x93NUMPY", 6);
  out += char(major);
  out += char(minor);
  for (size_t i = 0; i < length_bytes; ++i) out += char((dict.size() >> (8 * i)) & 0xFF);
  return out + dict + data;
}

std::string dict(const std::string& descr, const std::string& shape, bool fortran = false) {
  return "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") +
         ", 'shape': " + shape + ", }";
}

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

template <class T>
Matrix<T> counting_matrix(int64_t rows, int64_t cols) {
  Matrix<T> m(rows, cols);
  for (size_t i = 0; i < m.data.size(); ++i) m.data[i] = T(i) * T(3) / T(2) - T(7);
  return m;
}

// A python3 that imports `module`, or "" (the first python3 on PATH may be
// another installation than the one Debian's python3-* packages serve).
QString python_with(const QString& module) {
  for (const QString& exe : {QStringLiteral("python3"), QStringLiteral("/usr/bin/python3")}) {
    QProcess p;
    p.start(exe, {"-c", "import " + module});
    if (p.waitForFinished(60000) && p.exitStatus() == QProcess::NormalExit && p.exitCode() == 0) {
      return exe;
    }
  }
  return {};
}

}  // namespace

class NpyTest : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() { QVERIFY(dir_.isValid()); }

  void roundTrip_data() {
    QTest::addColumn<qint64>("rows");
    QTest::addColumn<qint64>("cols");
    QTest::newRow("3x4") << qint64(3) << qint64(4);
    QTest::newRow("1x1") << qint64(1) << qint64(1);
    QTest::newRow("1x2048") << qint64(1) << qint64(2048);
    QTest::newRow("100x2 (positions)") << qint64(100) << qint64(2);
    QTest::newRow("0x16 (empty)") << qint64(0) << qint64(16);
    QTest::newRow("123456789x0 (wide header)") << qint64(123456789) << qint64(0);
  }

  // Every writer's output reads back exactly, with a 64-byte aligned 1.0 header.
  void roundTrip() {
    QFETCH(qint64, rows);
    QFETCH(qint64, cols);
    const fs::path f32 = path("rt_f32.npy"), f64 = path("rt_f64.npy"), i64 = path("rt_i64.npy");

    const MatrixF mf = counting_matrix<float>(rows, cols);
    write_npy(f32, mf);
    const MatrixF back_f = read_npy_f32(f32);
    QCOMPARE(back_f.rows, rows);
    QCOMPARE(back_f.cols, cols);
    QVERIFY(back_f.data == mf.data);
    check_header(f32, "<f4", rows, cols);

    const MatrixD md = counting_matrix<double>(rows, cols);
    write_npy(f64, md);
    const MatrixD back_d = read_npy_f64(f64);
    QCOMPARE(back_d.rows, rows);
    QCOMPARE(back_d.cols, cols);
    QVERIFY(back_d.data == md.data);
    check_header(f64, "<f8", rows, cols);

    // No int64 reader exists: the header and the raw data are checked.
    const MatrixI64 mi = counting_matrix<int64_t>(rows, cols);
    write_npy(i64, mi);
    const NpyHeader h = check_header(i64, "<i8", rows, cols);
    const std::string bytes = read_file(i64);
    QCOMPARE(qint64(bytes.size()), h.data_offset + rows * cols * 8);
    QVERIFY(mi.data.empty() ||
            std::memcmp(bytes.data() + h.data_offset, mi.data.data(), mi.data.size() * 8) == 0);
  }

  // float64 files read as float32 and the other way round.
  void convertsBetweenFloatTypes() {
    const MatrixD md = counting_matrix<double>(5, 3);
    write_npy(path("d.npy"), md);
    const MatrixF as_f = read_npy_f32(path("d.npy"));
    QCOMPARE(as_f.shape(), std::string("5x3"));
    for (size_t i = 0; i < md.data.size(); ++i) QCOMPARE(as_f.data[i], float(md.data[i]));

    MatrixF mf(2, 2);
    mf.data = {0.1f, -2.5f, 1e30f, 3.0f};
    write_npy(path("f.npy"), mf);
    const MatrixD as_d = read_npy_f64(path("f.npy"));
    for (size_t i = 0; i < mf.data.size(); ++i) QCOMPARE(as_d.data[i], double(mf.data[i]));
  }

  // A large array crosses the reader's conversion chunks.
  void convertsLargeArrays() {
    const MatrixD md = counting_matrix<double>(70000, 3);
    write_npy(path("big.npy"), md);
    const MatrixF m = read_npy_f32(path("big.npy"));
    QCOMPARE(m.rows, md.rows);
    QCOMPARE(m.data.back(), float(md.data.back()));
    QCOMPARE(m.data[65536], float(md.data[65536]));
  }

  // A float32 file read as float32 (float64 as float64) is mapped, not
  // copied: the matrix equals the file, writing to it copies only the page
  // written and never reaches the file, a copy of it is its own, and it
  // outlives the file's replacement. Other types are read and converted.
  void mapsItsOwnTypeCopyOnWrite() {
    const fs::path p = path("mapped.npy");
    const MatrixF want = counting_matrix<float>(3000, 7);
    write_npy(p, want);
    const std::string before = read_file(p);
    MatrixF m = read_npy_f32(p);
    QVERIFY(m.data.mapped());
    QVERIFY(m.data == want.data);
    QCOMPARE(reinterpret_cast<uintptr_t>(m.data.data()) % alignof(float), uintptr_t(0));
    MatrixF copy = m;
    QVERIFY(!copy.data.mapped());
    m(0, 0) = -1.0f;
    m(2999, 6) = 42.0f;
    QCOMPARE(copy(0, 0), want(0, 0));
    QCOMPARE(read_file(p), before);  // the file is untouched
    QCOMPARE(read_npy_f32(p).data[0], want.data[0]);
    write_npy(p, counting_matrix<float>(2, 2));  // replaced (a new file, renamed)
    QCOMPARE(m(2999, 6), 42.0f);
    QCOMPARE(m(1500, 3), want(1500, 3));
    m.data.resize(5);  // leaves the mapping for the heap, keeping the values
    QVERIFY(!m.data.mapped());
    QCOMPARE(m.data[0], -1.0f);
    QCOMPARE(m.data[4], want.data[4]);

    write_npy(path("mapped64.npy"), counting_matrix<double>(40, 3));
    QVERIFY(read_npy_f64(path("mapped64.npy")).data.mapped());
    const MatrixF converted = read_npy_f32(path("mapped64.npy"));
    QVERIFY(!converted.data.mapped());
    QCOMPARE(converted(39, 2), float(counting_matrix<double>(40, 3)(39, 2)));
  }

  void overwritesAtomically() {
    QTemporaryDir dir;
    const fs::path p = fs::path(dir.path().toStdString()) / "db.npy";
    write_npy(p, counting_matrix<float>(4, 4));
    write_npy(p, counting_matrix<float>(2, 8));
    QCOMPARE(read_npy_f32(p).shape(), std::string("2x8"));
    QCOMPARE(std::distance(fs::directory_iterator(p.parent_path()), fs::directory_iterator()),
             std::ptrdiff_t(1));  // no temporary left behind
  }

  void writeIntoMissingFolderFails() {
    const fs::path p = path("no_such_folder") / "x.npy";
    EXPECT_STUN_ERROR(write_npy(p, counting_matrix<float>(1, 1)), "x.npy", "does not exist");
  }

  void handMadeFiles_data() {
    QTest::addColumn<QByteArray>("bytes");
    QTest::addColumn<qint64>("rows");
    QTest::addColumn<qint64>("cols");
    QTest::addColumn<int>("rank");

    const std::vector<float> f6 = {1, 2, 3, 4, 5, 6};
    const std::vector<double> d6 = {1, 2, 3, 4, 5, 6};
    const std::string f = raw_bytes(f6), d = raw_bytes(d6);
    auto row = [](const char* name, const std::string& bytes, qint64 r, qint64 c, int rank = 2) {
      QTest::newRow(name) << QByteArray(bytes.data(), int(bytes.size())) << r << c << rank;
    };
    row("v1.0 <f4", npy_bytes(1, 0, dict("<f4", "(2, 3)"), f), 2, 3);
    row("v2.0 <f4", npy_bytes(2, 0, dict("<f4", "(2, 3)"), f), 2, 3);
    row("v3.0 <f8", npy_bytes(3, 0, dict("<f8", "(3, 2)"), d), 3, 2);
    row("v1.0 <f8 1-D reads as Nx1", npy_bytes(1, 0, dict("<f8", "(6,)"), d), 6, 1, 1);
    row("v2.0 <f4 1-D", npy_bytes(2, 0, dict("<f4", "(6,)"), f), 6, 1, 1);
    row("native '=f4'", npy_bytes(1, 0, dict("=f4", "(6, 1)"), f), 6, 1);
    row("'|f8'", npy_bytes(1, 0, dict("|f8", "(1, 6)"), d), 1, 6);
    row("no byte order 'f4'", npy_bytes(1, 0, dict("f4", "(2, 3)"), f), 2, 3);
    row("Python 2 long sizes", npy_bytes(1, 0, dict("<f4", "(2L, 3L)"), f), 2, 3);
    row("16-byte aligned header", npy_bytes(1, 0, dict("<f4", "(3, 2)"), f, 16), 3, 2);
    row("unaligned header", npy_bytes(1, 0, dict("<f4", "(3, 2)"), f, 0), 3, 2);
    row("double quotes, other key order",
        npy_bytes(1, 0, "{\"shape\": (2, 3), \"fortran_order\": False, \"descr\": \"<f4\"}", f), 2,
        3);
    row("list shape, no trailing comma",
        npy_bytes(1, 0, "{'descr':'<f8','fortran_order':False,'shape':[3,2]}", d), 3, 2);
    row("extra key ignored",
        npy_bytes(1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), 'x': None}", f),
        2, 3);
    row("empty 0x4", npy_bytes(1, 0, dict("<f4", "(0, 4)"), ""), 0, 4);
  }

  // Files as numpy versions and other tools write them; all hold 1..6.
  void handMadeFiles() {
    QFETCH(QByteArray, bytes);
    QFETCH(qint64, rows);
    QFETCH(qint64, cols);
    QFETCH(int, rank);
    const fs::path p = path("hand.npy");
    write_file(p, bytes.toStdString());

    const MatrixF mf = read_npy_f32(p);
    const MatrixD md = read_npy_f64(p);
    QCOMPARE(mf.rows, rows);
    QCOMPARE(mf.cols, cols);
    QCOMPARE(md.rows, rows);
    QCOMPARE(md.cols, cols);
    for (size_t i = 0; i < mf.data.size(); ++i) {
      QCOMPARE(mf.data[i], float(i + 1));
      QCOMPARE(md.data[i], double(i + 1));
    }
    const NpyHeader h = read_npy_header(p);
    QCOMPARE(int(h.shape.size()), rank);
  }

  void badFiles_data() {
    QTest::addColumn<QByteArray>("bytes");
    QTest::addColumn<QString>("problem");
    const std::string f24(24, '\0');
    auto row = [](const char* name, const std::string& bytes, const char* problem) {
      QTest::newRow(name) << QByteArray(bytes.data(), int(bytes.size())) << QString(problem);
    };
    row("int32", npy_bytes(1, 0, dict("<i4", "(2, 3)"), f24),
        "dtype '<i4' is not float32 or float64");
    row("int64", npy_bytes(1, 0, dict("<i8", "(3,)"), f24),
        "dtype '<i8' is not float32 or float64");
    row("float16", npy_bytes(1, 0, dict("<f2", "(2, 3)"), f24),
        "dtype '<f2' is not float32 or float64");
    row("complex64", npy_bytes(1, 0, dict("<c8", "(3,)"), f24),
        "dtype '<c8' is not float32 or float64");
    row("object", npy_bytes(1, 0, dict("|O", "(3,)"), f24), "dtype '|O' is not float32");
    row("structured",
        npy_bytes(1, 0,
                  "{'descr': [('x', '<f4')], 'fortran_order': False, "
                  "'shape': (6,), }",
                  f24),
        "structured dtype");
    row("big-endian f4", npy_bytes(1, 0, dict(">f4", "(2, 3)"), f24), "dtype '>f4' is big-endian");
    row("big-endian f8", npy_bytes(1, 0, dict(">f8", "(3,)"), f24), "is big-endian");
    row("fortran order", npy_bytes(1, 0, dict("<f4", "(2, 3)", true), f24), "Fortran order");
    row("rank 3", npy_bytes(1, 0, dict("<f4", "(1, 2, 3)"), f24), "rank 3 (shape 1x2x3)");
    row("rank 0", npy_bytes(1, 0, dict("<f4", "()"), f24), "rank 0");
    row("truncated data", npy_bytes(1, 0, dict("<f4", "(100, 64)"), std::string(1200, '\0')),
        "file is truncated: header says 100x64 float32 (25600 bytes) but 1200 bytes of data "
        "follow");
    row("truncated float64", npy_bytes(2, 0, dict("<f8", "(4,)"), std::string(31, '\0')),
        "file is truncated: header says 4x1 float64 (32 bytes) but 31 bytes");
    row("shape overflows", npy_bytes(1, 0, dict("<f4", "(4611686018427387904, 8)"), f24),
        "file is truncated");
    row("garbage", std::string("this is not an array at all, just text"), "not a .npy file");
    row("empty file", std::string(), "not a .npy file");
    row("magic only", std::string("\x93NUMPY\x01", 7), "not a .npy file");
    row("version 4.0", npy_bytes(4, 0, dict("<f4", "(2, 3)"), f24),
        "unsupported .npy format version 4.0");
    row("no header length", std::string("\x93NUMPY\x02\x00\x10", 9), "truncated inside the header");
    row("huge header length", std::string("\x93NUMPY\x02\x00\xff\xff\xff\x7f", 12) + "{}",
        "header length 2147483647 exceeds");
    row("header cut short", npy_bytes(1, 0, dict("<f4", "(2, 3)"), "").substr(0, 40),
        "file is truncated: header length is 118 bytes but only 30 follow");
    row("unclosed tuple",
        npy_bytes(1, 0, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3}", f24),
        "cannot parse the header");
    row("deep nesting", npy_bytes(1, 0, "{'shape': " + std::string(500, '(') + "}", f24),
        "nesting too deep");
    row("not a dict", npy_bytes(1, 0, "[1, 2, 3]", f24), "cannot parse the header");
    row("unterminated string", npy_bytes(1, 0, "{'descr: 1}", f24), "unterminated string");
    row("missing shape", npy_bytes(1, 0, "{'descr': '<f4', 'fortran_order': False}", f24),
        "header has no 'shape'");
    row("missing descr", npy_bytes(1, 0, "{'fortran_order': False, 'shape': (6,)}", f24),
        "header has no 'descr'");
    row("descr not a string",
        npy_bytes(1, 0, "{'descr': 4, 'fortran_order': False, 'shape': (6,)}", f24),
        "'descr' is not a string");
    row("negative size", npy_bytes(1, 0, dict("<f4", "(-2, 3)"), f24), "sizes >= 0");
    row("number too large", npy_bytes(1, 0, dict("<f4", "(99999999999999999999, 1)"), f24),
        "number too large");
  }

  // Each bad file is rejected by both readers with a message naming it.
  void badFiles() {
    QFETCH(QByteArray, bytes);
    QFETCH(QString, problem);
    const fs::path p = path("bad_input.npy");
    write_file(p, bytes.toStdString());
    const std::string part = problem.toStdString();
    EXPECT_STUN_ERROR(read_npy_f32(p), "bad_input.npy", part);
    EXPECT_STUN_ERROR(read_npy_f64(p), "bad_input.npy", part);
  }

  void missingFile() {
    EXPECT_STUN_ERROR(read_npy_f32(path("nope.npy")), "nope.npy", "cannot open");
    EXPECT_STUN_ERROR(read_npy_header(path("nope.npy")), "nope.npy", "cannot open");
    EXPECT_STUN_ERROR(read_npy_f64(fs::path(dir_.path().toStdString())), dir_.path().toStdString(),
                      "is a folder");
  }

  // numpy reads what we write, and we read what numpy writes (1.0 and 2.0).
  void numpyCrossCheck() {
    const QString python = python_with("numpy");
    if (python.isEmpty()) QSKIP("python3 with numpy is not installed");
    write_npy(path("ours_f32.npy"), counting_matrix<float>(2, 3));
    write_npy(path("ours_f64.npy"), counting_matrix<double>(4, 1));
    write_npy(path("ours_i64.npy"), counting_matrix<int64_t>(3, 5));
    const char* script = R"(
import sys, numpy as np
from numpy.lib import format as fmt
d = sys.argv[1]
def counting(r, c, t): return (np.arange(r * c, dtype=t) * 3 / 2 - 7).astype(t).reshape(r, c)
a = np.load(d + '/ours_f32.npy'); assert a.dtype == np.float32 and (a == counting(2, 3, np.float32)).all()
b = np.load(d + '/ours_f64.npy'); assert b.dtype == np.float64 and (b == counting(4, 1, np.float64)).all()
c = np.load(d + '/ours_i64.npy'); assert c.dtype == np.int64 and (c == (np.arange(15) * 3 // 2 - 7).reshape(3, 5)).all()
np.save(d + '/np_f32.npy', np.arange(12, dtype=np.float32).reshape(3, 4) / 4)
np.save(d + '/np_f64_1d.npy', np.linspace(-1, 1, 5))
with open(d + '/np_v2.npy', 'wb') as f:
    fmt.write_array(f, np.arange(6, dtype=np.float64).reshape(2, 3), version=(2, 0))
print('ok')
)";
    QProcess p;
    p.start(python, {"-c", script, dir_.path()});
    QVERIFY(p.waitForFinished(120000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardError().constData());
    QCOMPARE(p.readAllStandardOutput().trimmed(), QByteArray("ok"));

    const MatrixF a = read_npy_f32(path("np_f32.npy"));
    QCOMPARE(a.shape(), std::string("3x4"));
    for (size_t i = 0; i < a.data.size(); ++i) QCOMPARE(a.data[i], float(i) / 4);
    const MatrixD b = read_npy_f64(path("np_f64_1d.npy"));
    QCOMPARE(b.shape(), std::string("5x1"));
    QCOMPARE(b.data[0], -1.0);
    QCOMPARE(b.data[4], 1.0);
    QCOMPARE(read_npy_header(path("np_v2.npy")).shape, (std::vector<int64_t>{2, 3}));
    const MatrixD c = read_npy_f64(path("np_v2.npy"));
    QCOMPARE(c.shape(), std::string("2x3"));
    QCOMPARE(c.data[5], 5.0);
  }

 private:
  fs::path path(const char* name) const { return fs::path(dir_.path().toStdString()) / name; }

  // Checks the writer's header: format 1.0, numpy's 64-byte alignment.
  NpyHeader check_header(const fs::path& p, const std::string& descr, qint64 rows, qint64 cols) {
    const NpyHeader h = read_npy_header(p);
    [&] {
      QCOMPARE(h.descr, descr);
      QCOMPARE(h.fortran_order, false);
      QCOMPARE(h.shape, (std::vector<int64_t>{rows, cols}));
      QCOMPARE(h.data_offset % 64, int64_t(0));
      const std::string bytes = read_file(p);
      QCOMPARE(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
      QCOMPARE(bytes[size_t(h.data_offset - 1)], '\n');
    }();
    return h;
  }

  QTemporaryDir dir_;
};

QTEST_APPLESS_MAIN(NpyTest)
#include "npy_test.moc"
