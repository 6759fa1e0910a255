// stun gui: the desktop application; with --screenshot, renders every view
// of a run file to PNG and exits (documentation, scripted checks).

#include <QApplication>
#include <QEventLoop>
#include <QSettings>
#include <QTemporaryDir>
#include <QTimer>

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <system_error>

#include "app/commands.h"
#include "app/derived_args.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/msls.h"
#include "core/torchio/numpy_pickle.h"
#include "core/util/error.h"
#include "core/util/output_set.h"
#include "core/util/text.h"
#include "ui/gui/main_window.h"
#include "ui/gui/message.h"
#include "ui/gui/reliability_view.h"
#include "ui/gui/session.h"

namespace stun::cli {

namespace {

// The command line of `stun gui`, each option bound to its field (the
// default); `has` tells whether an option was given.
struct GuiArgs {
  std::string run;  // RUN: a run file, a STUN result pickle or an MSLS folder
  std::string screenshot;
  int64_t query = 0;
  std::string method, slice;
  bool overlay = false;
  bool force = false;
  std::string against;
  int width = 1400, height = 900;
  std::string data, platform;
  DerivedArgs derived;
  const CLI::App* cmd = nullptr;  // where they were parsed

  // Whether option `option` (without dashes) was given.
  bool has(const std::string& option) const { return given(*cmd, option); }
  // Whether RUN was given.
  bool has_run() const { return cmd->get_option("RUN")->count() > 0; }
};

// Refuses what a scripted run (--screenshot) cannot open without a dialog,
// and --force without --screenshot.
void check_screenshot_input(const GuiArgs& a, bool pickle) {
  if (a.has("force") && !a.has("screenshot"))
    throw StunError("stun gui: --force does not apply (it is for --screenshot)");
  // A STUN result pickle needs its structure file; a scripted run cannot
  // answer the dialog that asks for it.
  if (pickle && a.has("screenshot") && !a.has("data"))
    throw StunError("stun gui: " + a.run +
                    " is a STUN result pickle; give its structure file with --data STRUCT.mat");
  // An MSLS folder is a dataset: the GUI embeds it after asking for the
  // checkpoints, which a scripted run cannot answer either.
  if (a.has_run() && a.has("screenshot") && is_msls_folder(a.run))
    throw StunError("stun gui: " + a.run +
                    " is an MSLS folder, a dataset: embed it first (stun embed --data " + a.run +
                    " --model NAME=CKPT --out run.h5)");
}

// Applies --method and --against to the open run; returns the error for an unknown name.
std::string pick_methods(const GuiArgs& a, ui::MainWindow& w) {
  const ui::Session* s = w.session();
  for (const char* option : {"method", "against"}) {
    if (!a.has(option) || !s) continue;
    const std::string& name = std::string(option) == "method" ? a.method : a.against;
    const int i = s->method_index(QString::fromStdString(name));
    if (i < 0) {
      std::string list;
      for (const ui::MethodData& m : s->methods)
        list += (list.empty() ? "" : ", ") + m.name.toStdString();
      return "stun gui: --" + std::string(option) + " " + name + ": " + a.run +
             " has no method of that name (it has " + list + ")";
    }
    if (std::string(option) == "method")
      w.set_method(i);
    else
      w.set_second_method(i);
  }
  return {};
}

// Opens the run file given on the command line (a STUN pickle with its --data).
bool open_run(const GuiArgs& a, bool pickle, ui::MainWindow& w) {
  const QString f = QString::fromStdString(a.run);
  if (pickle && a.has("data")) return w.open_stun_pickle(f, QString::fromStdString(a.data));
  return w.open_file(f);
}

// The Qt platform (--platform, offscreen for headless screenshots; empty:
// the environment's), or refuses to start without a display.
std::string choose_platform(const GuiArgs& a) {
  if (a.has("platform")) return a.platform;
  if (a.has("screenshot") && !display_available()) return "offscreen";
  if (!display_available() && !std::getenv("QT_QPA_PLATFORM")) {
    throw StunError(
        "stun gui: no display (DISPLAY / WAYLAND_DISPLAY unset); use '--platform offscreen' "
        "with --screenshot, or 'stun report' for headless figures");
  }
  return {};
}

// The --screenshot folder, made when missing; refuses a file, a folder that
// cannot be made or written, or one holding other output (output_set.h),
// naming it and why.
OutputFolder prepare_screenshot_folder(const GuiArgs& a) {
  namespace fs = std::filesystem;
  const std::string& dir = a.screenshot;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw StunError("stun gui: --screenshot " + dir + ": is a file, not a folder");
  OutputFolder folder(dir, {"stun gui --screenshot", a.run, {"*.png"}}, a.force);
  fs::create_directories(dir, ec);
  if (ec)
    throw StunError("stun gui: --screenshot " + dir + ": cannot make the folder: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw StunError("stun gui: --screenshot " + dir + ": " +
                    std::generic_category().message(errno));
  folder.begin();
  return folder;
}

// Renders every view to DIR and prints the files; an error naming the
// folder when a file could not be written. The previous screenshots that
// this set does not have go.
int save_screenshots(ui::MainWindow& w, OutputFolder& folder) {
  const std::string dir = folder.dir().string();
  const QStringList files = w.screenshot(QString::fromStdString(dir));
  std::vector<std::filesystem::path> names;
  for (const QString& f : files) {
    std::cout << shown(f.toStdString()) << "\n";
    names.push_back(std::filesystem::path(f.toStdString()).filename());
  }
  if (files.isEmpty()) throw StunError("stun gui: could not write the screenshots into " + dir);
  folder.commit(names);
  return 0;
}

// SIGINT, SIGTERM or SIGHUP closes the window as a quit would: its jobs
// stopped (MainWindow::closeEvent), nothing half-written.
void close_on_stop_signal(ui::MainWindow& w) {
  auto* poll = new QTimer(&w);
  QObject::connect(poll, &QTimer::timeout, &w, [&w] {
    if (!stop_requested()) return;
    w.close();
    QCoreApplication::quit();
  });
  poll->start(100);
}

// Applies --method/--against, --slice, --overlay and --query to the loaded
// run; returns why one of them cannot be applied (empty when all are).
std::string apply_view_options(const GuiArgs& a, ui::MainWindow& w) {
  if (std::string why = pick_methods(a, w); !why.empty()) return why;
  if (a.has("slice") && !w.set_slice(QString::fromStdString(a.slice)))
    return "stun gui: --slice " + a.slice + ": " + w.slice_error().toStdString();
  if (a.overlay) {
    auto* reliability = w.view_as<ui::ReliabilityView>("reliability");
    STUN_CHECK(reliability, "the window has no reliability diagram");
    reliability->set_overlay(true);
  }
  if (a.has("query")) w.set_current_query(a.query);
  return {};
}

// --screenshot: opens the run (or only the start page), renders every view to DIR, exits.
int run_screenshots(const GuiArgs& a, bool pickle, const DerivedOptions& derived) {
  OutputFolder folder = prepare_screenshot_folder(a);
  // Scripted: messages go to stderr, not to a modal box nobody can see.
  int warnings = 0;
  ui::set_message_hook([&](ui::MessageKind kind, const QString& title, const QString& text) {
    if (kind != ui::MessageKind::Information) ++warnings;
    std::cerr << "stun gui: " << title.toStdString() << ": " << text.toStdString() << "\n";
  });
  ui::MainWindow w;
  w.set_derived_options(derived);
  w.resize(a.width, a.height);
  w.show();
  if (!a.has_run()) {
    // No run file: the start page alone (DIR/start.png).
    ui::set_message_hook({});
    return save_screenshots(w, folder);
  }
  QEventLoop loop;
  bool ok = false;
  QString why;
  QObject::connect(&w, &ui::MainWindow::session_loaded, &loop, [&] {
    ok = true;
    loop.quit();
  });
  QObject::connect(&w, &ui::MainWindow::load_failed, &loop, [&](const QString& message) {
    why = message;
    loop.quit();
  });
  open_run(a, pickle, w);
  QTimer poll;
  QObject::connect(&poll, &QTimer::timeout, &loop, [&loop] {
    if (stop_requested()) loop.quit();
  });
  poll.start(100);
  loop.exec();
  ui::set_message_hook({});
  if (stop_requested()) throw Cancelled();
  if (!ok)
    throw StunError("stun gui: cannot open " + a.run +
                    (why.isEmpty() ? std::string() : ": " + why.toStdString()));
  if (const std::string why = apply_view_options(a, w); !why.empty()) throw StunError(why);
  return save_screenshots(w, folder);
}

// The interactive application: the window, the run if one is given, Qt's event loop.
int run_interactive(const GuiArgs& a, bool pickle, const DerivedOptions& derived) {
  ui::MainWindow w;
  w.set_derived_options(derived);
  w.show();
  close_on_stop_signal(w);
  // The view options apply to the run given on the command line, once it is
  // open; one that does not fit it (an unknown method, a condition on an
  // attribute the run lacks) is a warning, and the window stays open.
  if (a.has("method") || a.has("against") || a.has("slice") || a.has("query")) {
    QObject::connect(
        &w, &ui::MainWindow::session_loaded, &w,
        [&] {
          if (const std::string why = apply_view_options(a, w); !why.empty())
            ui::show_message(&w, ui::MessageKind::Warning, QObject::tr("Command line"),
                             QString::fromStdString(why));
        },
        Qt::SingleShotConnection);
  }
  if (a.has_run()) open_run(a, pickle, w);
  const int code = QApplication::exec();
  if (stop_requested()) throw Cancelled();
  return code;
}

int run_gui(const GuiArgs& a) {
  const DerivedOptions derived = derived_options(*a.cmd, a.derived);
  const bool pickle = a.has_run() && looks_like_pickle(a.run);
  check_screenshot_input(a, pickle);
  if (a.overlay && !a.has("slice")) throw StunError("stun gui: --overlay needs --slice CONDITION");
  const std::unique_ptr<QApplication> app = make_application(choose_platform(a));
  QApplication::setOrganizationName("STUN Studio");
  QApplication::setApplicationName("stun");

  // A headless screenshot must not change the user's settings (recent
  // files, the chosen metric): they go to a folder that is removed after.
  QTemporaryDir scratch_settings;
  const bool shots = a.has("screenshot");
  if (shots) {
    QSettings::setPath(QSettings::NativeFormat, QSettings::UserScope, scratch_settings.path());
    QSettings::setPath(QSettings::IniFormat, QSettings::UserScope, scratch_settings.path());
  }

  if (shots) return run_screenshots(a, pickle, derived);
  return run_interactive(a, pickle, derived);
}

}  // namespace

Run define_gui(CLI::App& cmd) {
  describe(cmd,
           "The desktop application: overview (Table I), query browser and pair view, interactive\n"
           "reliability diagram, histogram spread, precision-recall, query cleaning, map and\n"
           "training curves over one run file. Also what 'stun' with no command opens.\n"
           "With --screenshot DIR every view is rendered to DIR/<view>.png (without RUN: the\n"
           "start page to DIR/start.png) and the program exits; works under '--platform\n"
           "offscreen'.");
  auto a = std::make_shared<GuiArgs>();
  a->cmd = &cmd;
  CliOptions o(cmd);
  o.positional("RUN", a->run,
               "a run file (.h5), a STUN result pickle (with --data) or an MSLS folder (embedded "
               "after asking for the checkpoints)",
               false);
  o.text(OptionDoc("screenshot", "DIR",
                   "render every view of RUN (without one: the start page) to PNG files in DIR "
                   "and exit"),
         a->screenshot);
  o.flag(OptionDoc("force", "",
                   "for --screenshot: replace what DIR holds of another command's output, or PNG "
                   "files stun has no record of writing (new screenshots replace the previous "
                   "ones whole without it)"),
         a->force);
  o.integer(
      OptionDoc("query", "Q", "the query shown first: in the pair view and the query browser"),
      a->query);
  o.text(OptionDoc("method", "NAME", "the method shown first"), a->method);
  cmd.get_option("--method")->default_str("the first with an uncertainty");
  o.text(OptionDoc("slice", "CONDITION",
                   "restrict every chart to the queries satisfying CONDITION on their attributes "
                   "(e.g. 'haze > 0.3'), as the toolbar's slice box"),
         a->slice);
  o.flag(OptionDoc("overlay", "",
                   "with --slice: the reliability diagram draws the slice over the whole set"),
         a->overlay);
  o.text(OptionDoc("against", "NAME",
                   "a second method to compare with: its browser columns, its row in the pair "
                   "view, the Versus tab"),
         a->against);
  o.integer(OptionDoc("width", "W", "window width for --screenshot"), a->width);
  o.integer(OptionDoc("height", "H", "window height for --screenshot"), a->height);
  o.text(OptionDoc("data", "STRUCT_FILE",
                   "the structure file of a STUN result pickle given as RUN (else the GUI asks "
                   "for it)"),
         a->data);
  o.text(OptionDoc("platform", "NAME", "Qt platform plugin (e.g. offscreen, xcb, wayland)"),
         a->platform);
  describe_derived_args(
      a->derived, o,
      "every method without a variance of its own; the Methods menu toggles them per method");
  return [a] { return run_gui(*a); };
}

}  // namespace stun::cli
