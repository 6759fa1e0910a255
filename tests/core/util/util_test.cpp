// core/util: atomic writes leave either the old file or the new one and no
// temporary, whatever the writer does; reading names a missing file; the
// job context's stop check and progress reports; thread counts; the
// matrices' storage; names from files shown, never obeyed, in every format.

#include <QTemporaryDir>
#include <QtTest>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"
#include "core/util/text.h"
#include "core/util/threads.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

int files_in(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++n;
  }
  return n;
}

}  // namespace

class UtilTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;

  fs::path root() const { return dir_.path().toStdString(); }

 private slots:
  // The system's text for errno values, the same from any thread; an unknown
  // value still gives text, not an empty string.
  void errnoTextIsTheSystemsMessage() {
    QCOMPARE(errno_text(ENOENT), std::string("No such file or directory"));
    QCOMPARE(errno_text(EACCES), std::string("Permission denied"));
    QVERIFY(!errno_text(987654).empty());
    std::string from_thread;
    std::thread([&] { from_thread = errno_text(ENOSPC); }).join();
    QCOMPARE(from_thread, std::string("No space left on device"));
    // A missing file's error names the file and the system's reason.
    EXPECT_STUN_ERROR(read_text_file(root() / "missing.txt"), "missing.txt",
                      "No such file or directory");
  }

  void atomicWriteReplacesOrLeavesTheOldFile() {
    const fs::path f = root() / "a/out.txt";
    fs::create_directories(f.parent_path());
    write_text_atomically(f, "first\n");
    QCOMPARE(read_text_file(f), std::string("first\n"));
    write_text_atomically(f, "second\n");
    QCOMPARE(read_text_file(f), std::string("second\n"));
    // A writer that fails half-way: the old file stays, no temporary is left.
    QVERIFY_THROWS_EXCEPTION(std::runtime_error, write_atomically(f, [](const fs::path& tmp) {
                               std::ofstream(tmp) << "half";
                               throw std::runtime_error("disk full");
                             }));
    QCOMPARE(read_text_file(f), std::string("second\n"));
    QCOMPARE(files_in(f.parent_path()), 1);
    // A new file whose writer fails is not created at all.
    const fs::path g = root() / "a/new.txt";
    QVERIFY_THROWS_EXCEPTION(std::runtime_error, write_atomically(g, [](const fs::path& tmp) {
                               std::ofstream(tmp) << "x";
                               throw std::runtime_error("stop");
                             }));
    QVERIFY(!fs::exists(g));
    QCOMPARE(files_in(f.parent_path()), 1);
  }

  // What a killed writer leaves (".NAME.tmp-PID-N" of a dead process) is
  // removed; a live process's temporary and other names are kept.
  void staleTemporariesOfDeadProcessesAreRemoved() {
    QTemporaryDir tmp;
    const std::filesystem::path dir = tmp.path().toStdString();
    const pid_t child = fork();
    if (child == 0) _exit(0);
    QVERIFY(child > 0);
    int status = 0;
    QCOMPARE(waitpid(child, &status, 0), child);  // now a dead PID
    const std::string dead = std::to_string(child), alive = std::to_string(getpid());
    for (const std::string& name :
         {".last.pt.json.tmp-" + dead + "-8", ".run.h5.tmp-" + alive + "-0",
          "last.pt.tmp-" + dead + "-1", std::string(".x.tmp-abc-0"), ".y.tmp-" + dead + "-z",
          std::string("best.pt")}) {
      std::ofstream(dir / name) << "x";
    }
    QCOMPARE(remove_stale_temporaries(dir), 1);
    QVERIFY(!std::filesystem::exists(dir / (".last.pt.json.tmp-" + dead + "-8")));
    for (const std::string& kept :
         {".run.h5.tmp-" + alive + "-0", "last.pt.tmp-" + dead + "-1", std::string(".x.tmp-abc-0"),
          ".y.tmp-" + dead + "-z", std::string("best.pt")})
      QVERIFY2(std::filesystem::exists(dir / kept), kept.c_str());
    QCOMPARE(remove_stale_temporaries(dir / "missing"), 0);
  }

  void errorsNameTheFile() {
    EXPECT_STUN_ERROR_AT(read_text_file(root() / "missing.json"),
                         (root() / "missing.json").string(), "cannot open");
    EXPECT_STUN_ERROR_AT(write_text_atomically(root() / "no/such/folder/x.txt", "x"),
                         (root() / "no/such/folder/x.txt").string(), "does not exist");
  }

  // A failed comparison check names the expression, the file and line and
  // both values; each operand is evaluated once; a passing check is silent.
  void comparisonChecksPrintTheirOperands() {
    auto failure = [](const std::function<void()>& f) -> std::string {
      try {
        f();
      } catch (const std::logic_error& e) {
        return e.what();
      }
      return "(no failure)";
    };
    const int64_t rows = 3, cols = 4;
    const std::string eq = failure([&] { STUN_CHECK_EQ(rows, cols, "widths differ"); });
    QVERIFY2(eq.find("check 'rows == cols' failed (3 vs 4): widths differ") != std::string::npos,
             eq.c_str());
    QVERIFY2(eq.find("util_test.cpp:") != std::string::npos, eq.c_str());
    const std::string lt = failure([&] { STUN_CHECK_LT(cols, rows, ""); });
    QVERIFY2(lt.size() > 0 && lt.substr(lt.size() - 29) == "'cols < rows' failed (4 vs 3)",
             lt.c_str());
    const std::string name = "db.mat";
    const std::string text = failure([&] { STUN_CHECK_NE(name, std::string("db.mat"), "x"); });
    QVERIFY2(text.find("(db.mat vs db.mat): x") != std::string::npos, text.c_str());
    const std::string flag = failure([&] { STUN_CHECK_EQ(rows > 2, false, "y"); });
    QVERIFY2(flag.find("(true vs false)") != std::string::npos, flag.c_str());
    const std::string byte = failure([&] { STUN_CHECK_GE(uint8_t(7), uint8_t(9), "z"); });
    QVERIFY2(byte.find("(7 vs 9)") != std::string::npos, byte.c_str());
    int calls = 0;
    auto next = [&calls] { return ++calls; };
    STUN_CHECK_LE(next(), 1, "evaluated once");
    STUN_CHECK_GT(next(), 1, "evaluated once");
    QCOMPARE(calls, 2);
    QCOMPARE(failure([&] { STUN_CHECK_EQ(rows, 3, "no"); }), std::string("(no failure)"));
  }

  void jobContextStopsAndReports() {
    JobContext none;
    none.check_stop();  // no stop function: never stops
    none.report("stage", 1, 2);
    bool stop = false;
    std::vector<Progress> seen;
    JobContext ctx;
    ctx.stop = [&] { return stop; };
    ctx.progress = [&](const Progress& p) { seen.push_back(p); };
    ctx.check_stop();
    ctx.report("kNN", 3, 10, "detail");
    QCOMPARE(seen.size(), size_t(1));
    QCOMPARE(seen[0].stage, std::string("kNN"));
    QCOMPARE(seen[0].done, 3.0);
    QCOMPARE(seen[0].total, 10.0);
    QCOMPARE(seen[0].detail, std::string("detail"));
    stop = true;
    QVERIFY_THROWS_EXCEPTION(Cancelled, ctx.check_stop());
  }

  // Matrix storage behaves as the std::vector it replaced wherever the engine
  // uses it: fills, copies deep, moves, grows keeping its values, compares.
  void storageBehavesAsAVector() {
    Storage<float> a(5, 2.5f);
    QCOMPARE(a.size(), size_t(5));
    QCOMPARE(a[4], 2.5f);
    QCOMPARE(reinterpret_cast<uintptr_t>(a.data()) % 64, uintptr_t(0));
    Storage<float> b = a;
    b[0] = 1.0f;
    QCOMPARE(a[0], 2.5f);  // a copy is its own
    QVERIFY(a != b);
    b = a;
    QVERIFY(a == b);
    Storage<float> moved = std::move(b);
    QVERIFY(b.empty() && b.data() == nullptr);
    QVERIFY(moved == a);
    moved.resize(7);
    QCOMPARE(moved[4], 2.5f);
    QCOMPARE(moved[6], 0.0f);  // new values are zero, as a vector's
    moved.resize(2);
    QCOMPARE(moved.size(), size_t(2));
    moved.resize(3);
    QCOMPARE(moved[2], 0.0f);
    const float more[] = {7.0f, 8.0f};
    moved.append(more, more + 2);
    moved.push_back(9.0f);
    QVERIFY((moved == std::vector<float>{2.5f, 2.5f, 0.0f, 7.0f, 8.0f, 9.0f}));
    QCOMPARE(moved.back(), 9.0f);
    moved.assign(3, -1.0f);
    QVERIFY((moved.to_vector() == std::vector<float>{-1.0f, -1.0f, -1.0f}));
    Storage<int64_t> fromvec = std::vector<int64_t>{1, 2, 3};
    int64_t sum = 0;
    for (int64_t v : fromvec) sum += v;
    QCOMPARE(sum, int64_t(6));
    QCOMPARE(Storage<double>::uninitialized(1000).size(), size_t(1000));
    MatrixF m = MatrixF::uninitialized(4, 3);
    QCOMPARE(m.data.size(), size_t(12));
    QCOMPARE(MatrixF(2, 2).data[3], 0.0f);  // the plain constructor still zero-fills
    // Mapping: a file that is too short, or missing, maps nothing.
    const fs::path f = fs::path(dir_.path().toStdString()) / "bytes.bin";
    {
      std::ofstream o(f, std::ios::binary);
      const float vals[] = {1.0f, 2.0f, 3.0f, 4.0f};
      o.write(reinterpret_cast<const char*>(vals), sizeof vals);
    }
    const Storage<float> mapped = Storage<float>::map_file(f, 4, 3);
    QVERIFY(mapped.mapped());
    QVERIFY((mapped == std::vector<float>{2.0f, 3.0f, 4.0f}));
    QVERIFY(Storage<float>::map_file(f, 4, 4).empty());
    QVERIFY(Storage<float>::map_file(f, 2, 1).empty());  // misaligned for float
    QVERIFY(Storage<float>::map_file(f.string() + ".missing", 0, 1).empty());
  }

  // Every control character a file can hold comes out escaped, in every
  // format; printable text, in any script, comes out as it went in.
  void namesFromFilesAreShownNotObeyed() {
    auto utf8 = [](uint32_t cp) {
      std::string s;
      if (cp < 0x80) {
        s += char(cp);
      } else if (cp < 0x800) {
        s += char(0xC0 | (cp >> 6)), s += char(0x80 | (cp & 0x3F));
      } else {
        s += char(0xE0 | (cp >> 12)), s += char(0x80 | ((cp >> 6) & 0x3F));
        s += char(0x80 | (cp & 0x3F));
      }
      return s;
    };
    std::vector<uint32_t> controls;
    for (uint32_t c = 0; c < 0x20; ++c) controls.push_back(c);
    controls.push_back(0x7F);
    for (uint32_t c = 0x80; c < 0xA0; ++c) controls.push_back(c);
    for (uint32_t c : {0x061Cu, 0x200Eu, 0x200Fu, 0x202Au, 0x202Bu, 0x202Cu, 0x202Du, 0x202Eu,
                       0x2066u, 0x2067u, 0x2068u, 0x2069u, 0x2028u, 0x2029u, 0xFEFFu})
      controls.push_back(c);
    // No output may hold a raw control: C0, DEL, C1 (UTF-8 C2 80..9F), the
    // bidirectional and separator characters.
    auto raw_control = [&](const std::string& out) -> std::string {
      for (uint32_t c : controls) {
        const std::string enc = c == 0 ? std::string(1, '\0') : utf8(c);
        if (out.find(enc) != std::string::npos) return enc;
      }
      return {};
    };
    for (uint32_t c : controls) {
      const std::string name = "a" + (c == 0 ? std::string(1, '\0') : utf8(c)) + "b";
      for (const auto& [format, out] :
           std::vector<std::pair<const char*, std::string>>{{"shown", shown(name)},
                                                            {"csv", csv_field(name)},
                                                            {"markdown", markdown_text(name)},
                                                            {"latex", latex_text(name)},
                                                            {"html", html_text(name)}}) {
        QVERIFY2(raw_control(out).empty(),
                 qPrintable(QString("%1 of U+%2 keeps it raw").arg(format).arg(c, 4, 16)));
        QVERIFY2(out.front() == 'a' && out.back() == 'b',
                 qPrintable(QString("%1 of U+%2 lost the text around it").arg(format).arg(c)));
      }
      QVERIFY(needs_escaping(name));
    }
    // Readable escapes, and Keep keeps the line feed only.
    QCOMPARE(shown("split = test\nFAKE LINE"), std::string("split = test\\nFAKE LINE"));
    QCOMPARE(shown("a\x1b[2J\x07"), std::string("a\\x1b[2J\\x07"));
    QCOMPARE(shown("tab\there\r"), std::string("tab\\there\\r"));
    QCOMPARE(shown("x\u202Ey"), std::string("x\\u{202e}y"));
    QCOMPARE(shown("two\nlines\x1b", Newlines::Keep), std::string("two\nlines\\x1b"));
    // Bytes that are not UTF-8: a lone continuation, a truncated sequence,
    // an overlong slash, an encoded surrogate, a byte never in UTF-8.
    QCOMPARE(shown("a\x80z"), std::string("a\\x80z"));
    QCOMPARE(shown("a\xe2\x82"), std::string("a\\xe2\\x82"));
    QCOMPARE(shown("\xc0\xaf"), std::string("\\xc0\\xaf"));
    QCOMPARE(shown("\xed\xa0\x80"), std::string("\\xed\\xa0\\x80"));
    QCOMPARE(shown("\xff"), std::string("\\xff"));
    // Printable text is the identity: ASCII, accents, CJK, an emoji.
    for (const std::string ok :
         {"teacher", "stun:l2", "Zürich", "東京 24/7", "caf\u00e9 \U0001F600", "a\\b", "q 1.jpg"}) {
      QCOMPARE(shown(ok), ok);
      QVERIFY(!needs_escaping(ok));
    }
    // Each format's own markup.
    QCOMPARE(csv_field("a,b"), std::string("\"a,b\""));
    QCOMPARE(csv_field("say \"hi\""), std::string("\"say \"\"hi\"\"\""));
    QCOMPARE(csv_field(" padded"), std::string("\" padded\""));
    QCOMPARE(csv_field("two\nrows"), std::string("two\\nrows"));
    QCOMPARE(markdown_text("a|b*c_d"), std::string("a\\|b\\*c\\_d"));
    QCOMPARE(markdown_text("# head"), std::string("\\# head"));
    QCOMPARE(markdown_text("<script>"), std::string("\\<script\\>"));
    QCOMPARE(latex_text("a_b&c%d$e#f{g}h\\i^j~k"),
             std::string("a\\_b\\&c\\%d\\$e\\#f\\{g\\}h\\textbackslash{}i\\textasciicircum{}j"
                         "\\textasciitilde{}k"));
    QCOMPARE(html_text("<a href=\"x\">'&'</a>"),
             std::string("&lt;a href=&quot;x&quot;&gt;&#39;&amp;&#39;&lt;/a&gt;"));
    // JSON: the characters JSON leaves raw become \u escapes; the rest stays.
    QCOMPARE(json_escape_invisible("{\"n\":\"a\x7f\xc2\x9b\xe2\x80\xae Z\xc3\xbcrich\"}"),
             std::string("{\"n\":\"a\\u007f\\u009b\\u202e Z\xc3\xbcrich\"}"));
  }

  void threadCountsAreSetAndKept() {
    QVERIFY(hardware_threads() >= 1);
    const int before = thread_count();
    QCOMPARE(set_thread_count(1), 1);
    QCOMPARE(thread_count(), 1);
    set_thread_count(before);
    QCOMPARE(thread_count(), before);
  }
};

QTEST_GUILESS_MAIN(UtilTest)
#include "util_test.moc"
