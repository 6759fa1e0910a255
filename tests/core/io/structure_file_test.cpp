// NetVLAD structure files (docs/formats.md "NetVLAD structure files"): v5 and v7.3 round trips,
// every way re-exports store names and positions, files missing dbStruct or
// one of its fields, mis-shaped fields, damaged files, and a cross-check with
// scipy.io.loadmat.

#include <matio.h>

#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/io/structure_file.h"
#include "core/util/error.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

// matio allocates arrays from the sizes a file claims before reading them; on
// a damaged file that can be terabytes, which calloc refuses and matio reports
// as an error. Under AddressSanitizer (STUN_SANITIZE) such a request aborts
// unless the sanitizer is told to return null as the real allocator does.
extern "C" const char* __asan_default_options() { return "allocator_may_return_null=1"; }

Q_DECLARE_METATYPE(stun::MatVersion)
Q_DECLARE_METATYPE(stun::NameStorage)

namespace {

// A small Pittsburgh-like split.
PlaceDataset make_dataset(int ndb, int nq, const std::string& split = "test") {
  PlaceDataset d;
  d.split = split;
  d.utm_db = MatrixD(ndb, 2);
  for (int i = 0; i < ndb; ++i) {
    d.db_images.push_back("00" + std::to_string(i % 3) + "/00041" + std::to_string(i) +
                          "_pitch1_yaw" + std::to_string(i) + ".jpg");
    d.utm_db(i, 0) = 585000.25 + 3.5 * i;
    d.utm_db(i, 1) = 4477000.75 - 1.25 * i;
  }
  d.utm_q = MatrixD(nq, 2);
  for (int i = 0; i < nq; ++i) {
    d.q_images.push_back("q/" + std::to_string(1000 + i) + ".jpg");
    d.utm_q(i, 0) = 585010.0 + i;
    d.utm_q(i, 1) = 4477010.0 - 2.0 * i;
  }
  d.pos_dist_thr = 25;
  d.pos_dist_sq_thr = 625;
  d.non_triv_pos_dist_sq_thr = 100;
  return d;
}

void compare_datasets(const PlaceDataset& got, const PlaceDataset& want) {
  QCOMPARE(got.split, want.split);
  QCOMPARE(got.db_images, want.db_images);
  QCOMPARE(got.q_images, want.q_images);
  QCOMPARE(got.utm_db.shape(), want.utm_db.shape());
  QCOMPARE(got.utm_q.shape(), want.utm_q.shape());
  QVERIFY(got.utm_db.data == want.utm_db.data);
  QVERIFY(got.utm_q.data == want.utm_q.data);
  QCOMPARE(got.pos_dist_thr, want.pos_dist_thr);
  QCOMPARE(got.pos_dist_sq_thr, want.pos_dist_sq_thr);
  QCOMPARE(got.non_triv_pos_dist_sq_thr, want.non_triv_pos_dist_sq_thr);
  QVERIFY(got.db_root.empty());
  QVERIFY(got.q_root.empty());
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

// --- Building .mat files field by field with matio, to make the odd files
// other tools write (and the broken ones). Makers run when the file is written.

using Maker = std::function<matvar_t*()>;
struct Field {
  std::string name;
  Maker make;
};

Maker mat_double(size_t rows, size_t cols, std::vector<double> column_major) {
  return [=]() mutable {
    size_t dims[2] = {rows, cols};
    return Mat_VarCreate(nullptr, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, column_major.data(), 0);
  };
}

Maker mat_scalar(double v) { return mat_double(1, 1, {v}); }

Maker mat_int32(int32_t v) {
  return [=]() mutable {
    size_t dims[2] = {1, 1};
    return Mat_VarCreate(nullptr, MAT_C_INT32, MAT_T_INT32, 2, dims, &v, 0);
  };
}

// utm as MATLAB's 2 x N, or N x 2 when `transposed`.
Maker mat_utm(const MatrixD& utm, bool transposed = false) {
  const size_t n = size_t(utm.rows);
  std::vector<double> v(n * 2);
  for (size_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < 2; ++c) {
      v[transposed ? i + c * n : c + i * 2] = utm(int64_t(i), int64_t(c));
    }
  }
  return transposed ? mat_double(n, 2, v) : mat_double(2, n, v);
}

// Characters as MATLAB stores them: one byte (UTF-8/uint8) or two (uint16).
enum class Chars { Utf8, Uint8, Uint16 };

// An R x L char matrix of ASCII rows padded with `pad`, column-major.
Maker mat_char_matrix(const std::vector<std::string>& rows, Chars chars, char pad = ' ') {
  return [=] {
    size_t length = 0;
    for (const auto& r : rows) length = std::max(length, r.size());
    const size_t n = rows.size();
    std::vector<uint16_t> wide(n * length, uint16_t(uint8_t(pad)));
    for (size_t r = 0; r < n; ++r) {
      for (size_t c = 0; c < rows[r].size(); ++c) wide[r + c * n] = uint8_t(rows[r][c]);
    }
    size_t dims[2] = {n, length};
    if (chars == Chars::Uint16) {
      return Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT16, 2, dims, wide.data(), 0);
    }
    std::vector<uint8_t> narrow(wide.begin(), wide.end());
    return Mat_VarCreate(nullptr, MAT_C_CHAR, chars == Chars::Utf8 ? MAT_T_UTF8 : MAT_T_UINT8, 2,
                         dims, narrow.data(), 0);
  };
}

Maker mat_text(const std::string& text, Chars chars = Chars::Utf8) {
  return mat_char_matrix({text}, chars);
}

// A cell of char rows, N x 1 or 1 x N; `odd` (optional) replaces one cell.
Maker mat_cell(const std::vector<std::string>& names, Chars chars, bool row = false,
               Maker odd = nullptr, size_t odd_index = 0) {
  return [=] {
    size_t dims[2] = {row ? 1 : names.size(), row ? names.size() : 1};
    matvar_t* cell = Mat_VarCreate(nullptr, MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0);
    for (size_t i = 0; i < names.size(); ++i) {
      matvar_t* v = odd && i == odd_index ? odd() : mat_text(names[i], chars)();
      Mat_VarSetCell(cell, int(i), v);
    }
    return cell;
  };
}

Maker mat_cell_2d(size_t rows, size_t cols) {
  return [=] {
    size_t dims[2] = {rows, cols};
    matvar_t* cell = Mat_VarCreate(nullptr, MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0);
    for (size_t i = 0; i < rows * cols; ++i) {
      Mat_VarSetCell(cell, int(i), mat_text("x" + std::to_string(i) + ".jpg")());
    }
    return cell;
  };
}

// dbStruct's ten fields for `d`, as NetVLAD's files hold them.
std::vector<Field> standard_fields(const PlaceDataset& d, Chars chars = Chars::Utf8) {
  return {
      {"whichSet", mat_text(d.split, chars)},
      {"dbImageFns", mat_cell(d.db_images, chars)},
      {"utmDb", mat_utm(d.utm_db)},
      {"qImageFns", mat_cell(d.q_images, chars)},
      {"utmQ", mat_utm(d.utm_q)},
      {"numImages", mat_scalar(double(d.num_db()))},
      {"numQueries", mat_scalar(double(d.num_queries()))},
      {"posDistThr", mat_scalar(d.pos_dist_thr)},
      {"posDistSqThr", mat_scalar(d.pos_dist_sq_thr)},
      {"nonTrivPosDistSqThr", mat_scalar(d.non_triv_pos_dist_sq_thr)},
  };
}

void replace_field(std::vector<Field>& fields, const std::string& name, Maker make) {
  for (Field& f : fields) {
    if (f.name == name) f.make = std::move(make);
  }
}

void write_struct(const fs::path& path, const std::vector<Field>& fields,
                  MatVersion version = MatVersion::V5, const char* var_name = "dbStruct") {
  mat_t* mat =
      Mat_CreateVer(path.c_str(), nullptr, version == MatVersion::V73 ? MAT_FT_MAT73 : MAT_FT_MAT5);
  QVERIFY(mat);
  std::vector<const char*> names;
  for (const Field& f : fields) names.push_back(f.name.c_str());
  size_t dims[2] = {1, 1};
  matvar_t* s = Mat_VarCreateStruct(var_name, 2, dims, names.data(), unsigned(names.size()));
  for (const Field& f : fields) Mat_VarSetStructFieldByName(s, f.name.c_str(), 0, f.make());
  QCOMPARE(Mat_VarWrite(mat, s, MAT_COMPRESSION_NONE), 0);
  Mat_VarFree(s);
  QCOMPARE(Mat_Close(mat), 0);
}

void write_variable(const fs::path& path, const char* name, const Maker& make,
                    MatVersion version = MatVersion::V5) {
  mat_t* mat =
      Mat_CreateVer(path.c_str(), nullptr, version == MatVersion::V73 ? MAT_FT_MAT73 : MAT_FT_MAT5);
  QVERIFY(mat);
  matvar_t* v = make();
  v->name = strdup(name);  // makers create unnamed variables; Mat_VarFree frees the name
  QCOMPARE(Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE), 0);
  Mat_VarFree(v);
  QCOMPARE(Mat_Close(mat), 0);
}

const char* const kFieldOrder[] = {"whichSet",     "dbImageFns",         "utmDb",      "qImageFns",
                                   "utmQ",         "numImages",          "numQueries", "posDistThr",
                                   "posDistSqThr", "nonTrivPosDistSqThr"};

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

QVector<double> doubles(const QJsonValue& array) {
  QVector<double> out;
  for (const QJsonValue& v : array.toArray()) out << v.toDouble();
  return out;
}

}  // namespace

class StructureFileTest : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() { QVERIFY(dir_.isValid()); }

  void roundTrip_data() {
    QTest::addColumn<MatVersion>("version");
    QTest::addColumn<NameStorage>("storage");
    QTest::newRow("v5, cells") << MatVersion::V5 << NameStorage::Cell;
    QTest::newRow("v5, char matrix") << MatVersion::V5 << NameStorage::CharMatrix;
    QTest::newRow("v7.3, cells") << MatVersion::V73 << NameStorage::Cell;
    QTest::newRow("v7.3, char matrix") << MatVersion::V73 << NameStorage::CharMatrix;
  }

  void roundTrip() {
    QFETCH(MatVersion, version);
    QFETCH(NameStorage, storage);
    const fs::path p = path("pitts30k_test.mat");
    PlaceDataset d = make_dataset(11, 4);
    d.db_images[3] = "001/short.jpg";  // rows of different lengths in a char matrix
    d.pos_dist_sq_thr = 600;           // not 25^2, so a derived value would show
    write_structure_file(p, d, version, storage);

    const PlaceDataset back = read_structure_file(p);
    QCOMPARE(back.name, std::string("pitts30k"));
    compare_datasets(back, d);
  }

  // The v7.3 writer really writes HDF5 (matio here is built with it), v5 does not.
  void writesTheRequestedVersion() {
    const std::string hdf5_signature("\x89HDF\r\n\x1a\n", 8);
    write_structure_file(path("v5.mat"), make_dataset(3, 2), MatVersion::V5);
    write_structure_file(path("v73.mat"), make_dataset(3, 2), MatVersion::V73);
    const std::string v5 = read_bytes(path("v5.mat")), v73 = read_bytes(path("v73.mat"));
    QVERIFY(v5.rfind("MATLAB 5.0 MAT-file", 0) == 0);
    QVERIFY(v5.find(hdf5_signature) == std::string::npos);
    QVERIFY(v73.rfind("MATLAB 7.3 MAT-file", 0) == 0);
    QCOMPARE(v73.substr(512, 8), hdf5_signature);
  }

  void nonAsciiNames_data() { roundTrip_data(); }

  // UTF-8 names survive, including characters outside the BMP.
  void nonAsciiNames() {
    QFETCH(MatVersion, version);
    QFETCH(NameStorage, storage);
    PlaceDataset d = make_dataset(3, 2, "välidation");
    d.db_images = {"straße/ü_1.jpg", "東京/2.jpg", "emoji_😀.jpg"};
    d.q_images = {"q/ß.jpg", "plain.jpg"};
    const fs::path p = path("städte_val.mat");
    write_structure_file(p, d, version, storage);
    const PlaceDataset back = read_structure_file(p);
    QCOMPARE(back.name, std::string("städte"));
    compare_datasets(back, d);
  }

  void datasetNameFromFileName_data() {
    QTest::addColumn<QString>("file");
    QTest::addColumn<QString>("name");
    QTest::newRow("test") << QString("pitts30k_test.mat") << QString("pitts30k");
    QTest::newRow("train") << QString("pitts250k_train.mat") << QString("pitts250k");
    QTest::newRow("val") << QString("tokyoTM_val.mat") << QString("tokyoTM");
    QTest::newRow("no split") << QString("synth_city.mat") << QString("synth_city");
    QTest::newRow("split not at the end") << QString("a_test_b.mat") << QString("a_test_b");
  }

  void datasetNameFromFileName() {
    QFETCH(QString, file);
    QFETCH(QString, name);
    const fs::path p = path(file.toStdString().c_str());
    write_structure_file(p, make_dataset(2, 1));
    QCOMPARE(QString::fromStdString(read_structure_file(p).name), name);
  }

  void overwritesAtomically() {
    QTemporaryDir dir;
    const fs::path p = fs::path(dir.path().toStdString()) / "x_test.mat";
    write_structure_file(p, make_dataset(5, 2));
    write_structure_file(p, make_dataset(2, 1), MatVersion::V73);
    QCOMPARE(read_structure_file(p).num_db(), int64_t(2));
    QCOMPARE(std::distance(fs::directory_iterator(p.parent_path()), fs::directory_iterator()),
             std::ptrdiff_t(1));  // no temporary left behind
  }

  // The writer refuses an inconsistent dataset and leaves no file.
  void writerValidates() {
    PlaceDataset d = make_dataset(4, 2);
    d.db_images.pop_back();
    const fs::path p = path("bad_out.mat");
    EXPECT_STUN_ERROR(write_structure_file(p, d), "bad_out.mat", "3 database image names");
    QVERIFY(!fs::exists(p));
    d = make_dataset(4, 2);
    d.utm_q(1, 1) = std::nan("");
    EXPECT_STUN_ERROR(write_structure_file(p, d), "bad_out.mat", "query position 1");
    QVERIFY(!fs::exists(p));
  }

  void otherTools_data() {
    QTest::addColumn<MatVersion>("version");
    QTest::addColumn<int>("variant");
    const char* names[] = {"Nx1 cells, UTF-8",     "1xN cells",           "cells of uint16 chars",
                           "cells of uint8 chars", "char matrix, spaces", "char matrix, NULs",
                           "uint16 char matrix",   "Nx2 positions",       "int32 counts",
                           "empty cell element"};
    for (int v = 0; v < 10; ++v) {
      QTest::newRow((std::string("v5, ") + names[v]).c_str()) << MatVersion::V5 << v;
      QTest::newRow((std::string("v7.3, ") + names[v]).c_str()) << MatVersion::V73 << v;
    }
  }

  // Files as MATLAB, scipy and re-exports write them, built with matio.
  void otherTools() {
    QFETCH(MatVersion, version);
    QFETCH(int, variant);
    PlaceDataset d = make_dataset(5, 3, "train");
    std::vector<Field> fields = standard_fields(d);
    switch (variant) {
      case 0:
        break;
      case 1:
        replace_field(fields, "dbImageFns", mat_cell(d.db_images, Chars::Utf8, true));
        break;
      case 2:
        fields = standard_fields(d, Chars::Uint16);
        break;
      case 3:
        fields = standard_fields(d, Chars::Uint8);
        break;
      case 4:
        replace_field(fields, "dbImageFns", mat_char_matrix(d.db_images, Chars::Utf8));
        break;
      case 5:
        replace_field(fields, "qImageFns", mat_char_matrix(d.q_images, Chars::Utf8, '\0'));
        break;
      case 6:
        replace_field(fields, "dbImageFns", mat_char_matrix(d.db_images, Chars::Uint16));
        break;
      case 7:
        replace_field(fields, "utmDb", mat_utm(d.utm_db, true));
        break;
      case 8:
        replace_field(fields, "numImages", mat_int32(5));
        replace_field(fields, "numQueries", mat_int32(3));
        break;
      case 9:
        d.q_images[1] = "";
        replace_field(fields, "qImageFns",
                      mat_cell(d.q_images, Chars::Utf8, false, mat_double(0, 0, {}), 1));
        break;
    }
    const fs::path p = path("tool_train.mat");
    write_struct(p, fields, version);
    compare_datasets(read_structure_file(p), d);
  }

  // A 2x2 utmDb is read as 2xN (easting row, northing row).
  void twoByTwoPositionsAreTwoByN() {
    PlaceDataset d = make_dataset(2, 1);
    std::vector<Field> fields = standard_fields(d);
    replace_field(fields, "utmDb", mat_double(2, 2, {1, 2, 3, 4}));
    write_struct(path("two_test.mat"), fields);
    const PlaceDataset back = read_structure_file(path("two_test.mat"));
    QVERIFY((back.utm_db.data == std::vector<double>{1, 2, 3, 4}));
  }

  void noDbStruct_data() {
    QTest::addColumn<MatVersion>("version");
    QTest::newRow("v5") << MatVersion::V5;
    QTest::newRow("v7.3") << MatVersion::V73;
  }

  void noDbStruct() {
    QFETCH(MatVersion, version);
    const fs::path p = path("other_test.mat");
    write_variable(p, "someOtherVariable", mat_scalar(3), version);
    EXPECT_STUN_ERROR(read_structure_file(p), "other_test.mat", "no variable 'dbStruct'");
    EXPECT_STUN_ERROR(read_structure_file(p), "other_test.mat", "someOtherVariable");
  }

  void dbStructNotAStruct() {
    write_variable(path("flat.mat"), "dbStruct", mat_double(1, 3, {1, 2, 3}));
    EXPECT_STUN_ERROR(read_structure_file(path("flat.mat")), "flat.mat",
                      "dbStruct is a 1x3 double, expected a struct");
  }

  void missingField_data() {
    QTest::addColumn<MatVersion>("version");
    QTest::addColumn<QString>("field");
    for (const char* f : kFieldOrder) {
      QTest::newRow((std::string("v5 ") + f).c_str()) << MatVersion::V5 << QString(f);
    }
    QTest::newRow("v7.3 utmQ") << MatVersion::V73 << QString("utmQ");
    QTest::newRow("v7.3 nonTrivPosDistSqThr") << MatVersion::V73 << QString("nonTrivPosDistSqThr");
  }

  void missingField() {
    QFETCH(MatVersion, version);
    QFETCH(QString, field);
    std::vector<Field> fields = standard_fields(make_dataset(4, 2));
    fields.erase(std::remove_if(fields.begin(), fields.end(),
                                [&](const Field& f) { return f.name == field.toStdString(); }),
                 fields.end());
    QCOMPARE(fields.size(), size_t(9));
    write_struct(path("x.mat"), fields, version);
    EXPECT_STUN_ERROR(read_structure_file(path("x.mat")), "x.mat",
                      "dbStruct has no field '" + field.toStdString() + "'");
  }

  void badField_data() {
    QTest::addColumn<int>("which");
    QTest::addColumn<QString>("problem");
    QTest::newRow("utmDb 3xN") << 0 << QString("dbStruct.utmDb has shape 3x10, expected 2xN");
    QTest::newRow("utmDb too short")
        << 1
        << QString(
               "dbStruct.utmDb has 9 positions but dbStruct.dbImageFns "
               "has 10 names");
    QTest::newRow("numImages") << 2
                               << QString("dbStruct.numImages is 9 but dbStruct.dbImageFns has 10");
    QTest::newRow("numQueries") << 3
                                << QString(
                                       "dbStruct.numQueries is 2.5 but dbStruct.qImageFns has 3");
    QTest::newRow("threshold as text")
        << 4 << QString("dbStruct.posDistThr is a 1x2 char, expected a scalar");
    QTest::newRow("threshold as vector") << 5
                                         << QString(
                                                "dbStruct.nonTrivPosDistSqThr is a 1x2 double, "
                                                "expected a scalar");
    QTest::newRow("names as numbers")
        << 6
        << QString(
               "dbStruct.dbImageFns is a 10x1 double, expected a cell "
               "array of char or a char matrix");
    QTest::newRow("names as 2-D cell")
        << 7 << QString("dbStruct.dbImageFns is a 2x5 cell, expected an Nx1");
    QTest::newRow("a name that is a number")
        << 8
        << QString(
               "dbStruct.qImageFns{2} is a 1x3 double, expected a "
               "char row");
    QTest::newRow("NaN position") << 9 << QString("query position 0 ('q/1000.jpg') is not finite");
    QTest::newRow("whichSet as number")
        << 10 << QString("dbStruct.whichSet is a 1x1 double, expected a char");
    QTest::newRow("utmQ as text") << 11
                                  << QString(
                                         "dbStruct.utmQ is a 1x3 char, expected a 2xN real matrix");
  }

  void badField() {
    QFETCH(int, which);
    QFETCH(QString, problem);
    const PlaceDataset d = make_dataset(10, 3);
    std::vector<Field> fields = standard_fields(d);
    std::vector<double> v(30, 1.0);
    switch (which) {
      case 0:
        replace_field(fields, "utmDb", mat_double(3, 10, v));
        break;
      case 1:
        replace_field(fields, "utmDb", mat_double(2, 9, v));
        break;
      case 2:
        replace_field(fields, "numImages", mat_scalar(9));
        break;
      case 3:
        replace_field(fields, "numQueries", mat_scalar(2.5));
        break;
      case 4:
        replace_field(fields, "posDistThr", mat_text("25"));
        break;
      case 5:
        replace_field(fields, "nonTrivPosDistSqThr", mat_double(1, 2, {100, 100}));
        break;
      case 6:
        replace_field(fields, "dbImageFns", mat_double(10, 1, v));
        break;
      case 7:
        replace_field(fields, "dbImageFns", mat_cell_2d(2, 5));
        break;
      case 8:
        replace_field(fields, "qImageFns",
                      mat_cell(d.q_images, Chars::Utf8, false, mat_double(1, 3, {1, 2, 3}), 1));
        break;
      case 9:
        replace_field(fields, "utmQ", mat_double(2, 3, {std::nan(""), 1, 2, 3, 4, 5}));
        break;
      case 10:
        replace_field(fields, "whichSet", mat_scalar(1));
        break;
      case 11:
        replace_field(fields, "utmQ", mat_text("abc"));
        break;
    }
    write_struct(path("pitts30k_test.mat"), fields);
    EXPECT_STUN_ERROR(read_structure_file(path("pitts30k_test.mat")), "pitts30k_test.mat",
                      problem.toStdString());
  }

  void damagedFiles_data() {
    QTest::addColumn<int>("which");
    QTest::addColumn<QString>("problem");
    QTest::newRow("missing file") << 0 << QString("file does not exist");
    QTest::newRow("a folder") << 1 << QString("not a regular file");
    QTest::newRow("tiny file") << 2 << QString("too short");
    QTest::newRow("garbage") << 3 << QString("not a MATLAB v5 or v7.3 .mat file");
    QTest::newRow("v5 truncated") << 4 << QString("");
    QTest::newRow("v7.3 truncated") << 5 << QString("");
    QTest::newRow("v7.3 header, no HDF5") << 6 << QString("not a MATLAB v5 or v7.3 .mat file");
  }

  // Damaged files give a StunError naming the file, never a crash.
  void damagedFiles() {
    QFETCH(int, which);
    QFETCH(QString, problem);
    const fs::path p = path("broken_test.mat");
    fs::remove_all(p);
    std::mt19937 rng(3);
    std::string bytes;
    switch (which) {
      case 0:
        break;
      case 1:
        fs::create_directory(p);
        break;
      case 2:
        write_bytes(p, "MATLAB 5.0");
        break;
      case 3:
        for (int i = 0; i < 4000; ++i) bytes += char(rng());
        write_bytes(p, bytes);
        break;
      case 4:
      case 5:
        write_structure_file(p, make_dataset(200, 50),
                             which == 4 ? MatVersion::V5 : MatVersion::V73);
        bytes = read_bytes(p);
        write_bytes(p, bytes.substr(0, bytes.size() / 2));
        break;
      case 6:
        write_structure_file(p, make_dataset(3, 2), MatVersion::V73);
        bytes = read_bytes(p);
        write_bytes(p, bytes.substr(0, 512) + std::string(4096, 'x'));
        break;
    }
    EXPECT_STUN_ERROR(read_structure_file(p), "broken_test.mat", problem.toStdString());
  }

  // Flipped bits anywhere in an uncompressed v5 file (as scipy writes them):
  // a StunError naming the file or a valid dataset, never a crash. Some flips
  // make matio allocate from a damaged size before our checks see it (up to
  // ~1 GB for a moment), so the trials are few.
  void corruptedBytes() {
    const fs::path good = path("good_test.mat"), bad = path("bad_test.mat");
    PlaceDataset d = make_dataset(30, 10);
    std::vector<Field> fields = standard_fields(d);
    write_struct(good, fields);  // uncompressed, so flips reach the headers
    const std::string bytes = read_bytes(good);
    std::mt19937 rng(11);
    int errors = 0;
    for (int trial = 0; trial < 100; ++trial) {
      std::string damaged = bytes;
      for (int k = 0; k < 4; ++k)
        damaged[128 + rng() % (damaged.size() - 128)] ^= char(1 << (rng() % 8));
      write_bytes(bad, damaged);
      try {
        read_structure_file(bad);
      } catch (const StunError& e) {
        QVERIFY2(std::string(e.what()).find("bad_test.mat") != std::string::npos, e.what());
        ++errors;
      }
    }
    QVERIFY(errors > 0);
  }

  void scipyCrossCheck_data() {
    QTest::addColumn<NameStorage>("storage");
    QTest::newRow("cells") << NameStorage::Cell;
    QTest::newRow("char matrix") << NameStorage::CharMatrix;
  }

  // scipy.io.loadmat sees dbStruct with the ten fields in order and our values.
  void scipyCrossCheck() {
    QFETCH(NameStorage, storage);
    const QString python = python_with("scipy.io");
    if (python.isEmpty()) QSKIP("python3 with scipy is not installed");
    const PlaceDataset d = make_dataset(6, 3);
    const fs::path p = path("pitts30k_test.mat");
    write_structure_file(p, d, MatVersion::V5, storage);

    const char* script = R"(
import sys, json, scipy.io
s = scipy.io.loadmat(sys.argv[1])['dbStruct']
assert s.shape == (1, 1), s.shape
v = s[0, 0]
def names(x):
    if x.dtype == object:
        return [str(c[0]) if c.size else '' for c in x.ravel()]
    return [str(r).rstrip() for r in x]
print(json.dumps({
    'fields': list(s.dtype.names),
    'whichSet': str(v['whichSet'][0]),
    'dbImageFns': names(v['dbImageFns']),
    'qImageFns': names(v['qImageFns']),
    'utmDbShape': list(v['utmDb'].shape),
    'utmDb': v['utmDb'].tolist(),
    'utmQ': v['utmQ'].tolist(),
    'scalars': [float(v[k][0, 0]) for k in s.dtype.names[5:]],
}))
)";
    QProcess proc;
    proc.start(python, {"-c", script, QString::fromStdString(p.string())});
    QVERIFY(proc.waitForFinished(120000));
    QVERIFY2(proc.exitCode() == 0, proc.readAllStandardError().constData());
    const QJsonObject o = QJsonDocument::fromJson(proc.readAllStandardOutput()).object();

    QStringList fields;
    for (const char* f : kFieldOrder) fields << f;
    QCOMPARE(o["fields"].toVariant().toStringList(), fields);
    QCOMPARE(o["whichSet"].toString(), QString("test"));
    QStringList db, q;
    for (const auto& n : d.db_images) db << QString::fromStdString(n);
    for (const auto& n : d.q_images) q << QString::fromStdString(n);
    QCOMPARE(o["dbImageFns"].toVariant().toStringList(), db);
    QCOMPARE(o["qImageFns"].toVariant().toStringList(), q);
    QCOMPARE(doubles(o["utmDbShape"]), (QVector<double>{2, 6}));
    for (int i = 0; i < 6; ++i) {
      QCOMPARE(o["utmDb"][0][i].toDouble(), d.utm_db(i, 0));
      QCOMPARE(o["utmDb"][1][i].toDouble(), d.utm_db(i, 1));
    }
    QCOMPARE(o["utmQ"][1][2].toDouble(), d.utm_q(2, 1));
    QCOMPARE(doubles(o["scalars"]), (QVector<double>{6, 3, 25, 625, 100}));
  }

  // h5py sees the v7.3 file as MATLAB does: a struct group whose MATLAB_fields
  // attribute lists the ten fields in order.
  void h5pyCrossCheckV73() {
    const QString python = python_with("h5py");
    if (python.isEmpty()) QSKIP("python3 with h5py is not installed");
    const PlaceDataset d = make_dataset(4, 2);
    const fs::path p = path("pitts30k_test.mat");
    write_structure_file(p, d, MatVersion::V73);
    const char* script = R"(
import sys, h5py
f = h5py.File(sys.argv[1], 'r')
g = f['dbStruct']
assert g.attrs['MATLAB_class'] == b'struct', g.attrs['MATLAB_class']
order = [b''.join(name).decode() for name in g.attrs['MATLAB_fields']]
print(order == sys.argv[2].split(',') and sorted(g.keys()) == sorted(order))
print(g['utmDb'].shape, g['numImages'][()].item())
)";
    QStringList fields;
    for (const char* f : kFieldOrder) fields << f;
    QProcess proc;
    proc.start(python, {"-c", script, QString::fromStdString(p.string()), fields.join(',')});
    QVERIFY(proc.waitForFinished(120000));
    QVERIFY2(proc.exitCode() == 0, proc.readAllStandardError().constData());
    // HDF5 stores MATLAB's 2 x N as N x 2 (row-major view of column-major).
    QCOMPARE(QString(proc.readAllStandardOutput()).trimmed(), QString("True\n(4, 2) 4.0"));
  }

 private:
  fs::path path(const char* name) const { return fs::path(dir_.path().toStdString()) / name; }

  QTemporaryDir dir_;
};

QTEST_APPLESS_MAIN(StructureFileTest)
#include "structure_file_test.moc"
