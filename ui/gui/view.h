#pragma once
// The one interface of the window's views (the tabs and the docks beside
// the query browser). A view is made by its factory in the registry
// (ui/gui/views.cpp, the one list of views), shown where place() says,
// attached once to the window's ViewState and QuerySelection, and from then
// on draws itself from them: MainWindow never sets a view's fields.
//
// Adding a view: one file that defines the view and its factory
// (`View* make_<name>_view()`), and its line in ui/gui/views.def. The
// window gives it a tab (or a dock), a screenshot, its figure's export and
// its settings.

#include <QImage>
#include <QString>

QT_BEGIN_NAMESPACE
class QMenu;
class QObject;
class QSettings;
class QWidget;
QT_END_NAMESPACE

namespace stun::ui {

class Figure;
class FigureView;
class ImageCache;
class QuerySelection;
class ViewState;
struct ScatterPicker;

// What a view observes and asks through.
struct ViewContext {
  ViewState* state = nullptr;
  QuerySelection* selection = nullptr;  // the shown queries; requests to show others
  ImageCache* images = nullptr;         // the window's decoded images
};

class View {
 public:
  enum class Place {
    Tab,         // a tab of the central area
    ScrollTab,   // a tab, in a scroll area (content taller than the window)
    BottomDock,  // a dock under the tabs
    RightDock,   // a dock beside the query browser, tabified with it
  };

  virtual ~View() = default;

  // The view's name ("histogram_spread"): its widget's object name, its
  // screenshot's file name and its settings' group.
  virtual QString name() const = 0;
  // The tab's or dock's title ("Histogram spread").
  virtual QString title() const = 0;
  virtual Place place() const { return Place::Tab; }
  // The widget the window shows.
  virtual QWidget* widget() = 0;
  // Starts observing the window's state (called once, before any session).
  virtual void attach(const ViewContext& context) = 0;
  // The figure the view exports (the context menu, tests), null for none.
  virtual FigureView* figure_view() { return nullptr; }
  // The view as the screenshot mode saves it.
  virtual QImage screenshot();
  // Its settings, kept across sessions (QSettings, group name()).
  virtual void save_settings(QSettings& /*settings*/) const {}
  virtual void restore_settings(const QSettings& /*settings*/) {}
  // Entries of the window's View menu.
  virtual void add_menu_actions(QMenu& /*menu*/) {}
};

// Adds the slice in force and its count to the title of the figure in
// `view` (nothing without a slice or a figure).
void mark_slice(FigureView* view, const ViewState& state);

// A click on any scatter series of chart `chart` of `figure` asks
// `selection` for the query `picker` finds there (picker's queries are the
// run's). `context` ends the connections.
void ask_for_clicked_queries(Figure& figure, const char* chart, const ScatterPicker& picker,
                             QuerySelection* selection, QObject* context);

}  // namespace stun::ui
