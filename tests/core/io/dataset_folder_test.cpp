// Where a dataset's files are (core/io/dataset_folder.h), the one rule that
// `stun embed`, the trainers, the experiment, the demo and the GUI share:
// the split's structure file in structure/ or beside it, the image folders
// beside the structure/ folder or beside the file, given folders as they
// are, and a clear error naming the file and the option otherwise.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/io/dataset_folder.h"
#include "core/io/structure_file.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

PlaceDataset small_split(const std::string& split) {
  PlaceDataset d;
  d.name = "tiny";
  d.split = split;
  d.utm_db = MatrixD(2, 2, 1.0);
  d.utm_q = MatrixD(1, 2, 1.0);
  d.db_images = {"a.jpg", "b.jpg"};
  d.q_images = {"q.jpg"};
  return d;
}

}  // namespace

class DatasetFolderTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;

  fs::path root() const { return dir_.path().toStdString(); }

 private slots:
  void findsTheSplitInStructureOrBeside() {
    const fs::path a = root() / "a";
    fs::create_directories(a / "structure");
    write_structure_file(a / "structure/tiny_train.mat", small_split("train"));
    write_structure_file(a / "structure/tiny_test.mat", small_split("test"));
    QCOMPARE(find_structure_file(a, "train"), a / "structure/tiny_train.mat");
    QCOMPARE(find_structure_file(a / "structure", "test"), a / "structure/tiny_test.mat");
    EXPECT_STUN_ERROR(find_structure_file(a, "val"), (a / "structure").string(),
                      "no *_val.mat structure file");
    write_structure_file(a / "structure/other_train.mat", small_split("train"));
    EXPECT_STUN_ERROR(find_structure_file(a, "train"), (a / "structure").string(),
                      "more than one *_train.mat");
    EXPECT_STUN_ERROR(find_structure_file(root() / "missing", "train"),
                      (root() / "missing").string(), "not a folder of structure files");
  }

  void imageFoldersBesideTheStructureFolder() {
    const fs::path b = root() / "b";
    const fs::path s = b / "structure/tiny_test.mat";
    fs::create_directories(s.parent_path());
    write_structure_file(s, small_split("test"));
    // None yet: the error names the file, both places and the option.
    EXPECT_STUN_ERROR_AT(read_dataset_split(s), s.string(), "no 'database' image folder");
    EXPECT_STUN_ERROR(read_dataset_split(s), (b / "database").string(), "--db-root");
    fs::create_directories(b / "database");
    EXPECT_STUN_ERROR(read_dataset_split(s), s.string(), "--q-root");
    fs::create_directories(b / "queries");
    const PlaceDataset d = read_dataset_split(s);
    QCOMPARE(d.db_root, (b / "database").string());
    QCOMPARE(d.q_root, (b / "queries").string());
    QCOMPARE(d.num_db(), int64_t(2));
  }

  void imageFoldersBesideTheFile() {
    // The NetVLAD release keeps datasets/pitts30k_test.mat with images elsewhere;
    // a flat folder keeps them beside the file.
    const fs::path c = root() / "c";
    const fs::path s = c / "tiny_test.mat";
    fs::create_directories(c);
    write_structure_file(s, small_split("test"));
    fs::create_directories(c / "database");
    fs::create_directories(c / "queries");
    const PlaceDataset d = read_dataset_split(s);
    QCOMPARE(d.db_root, (c / "database").string());
    QCOMPARE(d.q_root, (c / "queries").string());
  }

  void givenFoldersAreUsedAndChecked() {
    const fs::path s = root() / "c/tiny_test.mat";
    const fs::path elsewhere = root() / "images";
    fs::create_directories(elsewhere / "db");
    fs::create_directories(elsewhere / "q");
    const PlaceDataset d = read_dataset_split(s, elsewhere / "db", elsewhere / "q");
    QCOMPARE(d.db_root, (elsewhere / "db").string());
    QCOMPARE(d.q_root, (elsewhere / "q").string());
    EXPECT_STUN_ERROR_AT(read_dataset_split(s, elsewhere / "nope"), (elsewhere / "nope").string(),
                         "image folder does not exist");
    // Only the missing one is given: the other is found.
    const PlaceDataset e = read_dataset_split(s, {}, elsewhere / "q");
    QCOMPARE(e.db_root, (root() / "c/database").string());
  }
};

QTEST_GUILESS_MAIN(DatasetFolderTest)
#include "dataset_folder_test.moc"
