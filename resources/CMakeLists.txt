# resources: what the application carries besides code. stun.qrc (the icon,
# the style sheet, the About text) is compiled into the GUI library
# (ui/CMakeLists.txt); the desktop entry, the AppStream metainfo and the
# icons are installed here by `cmake --install`. The PNG sizes are the SVG
# rendered with QSvgRenderer.

include(GNUInstallDirs)
install(FILES stun-studio.desktop DESTINATION ${CMAKE_INSTALL_DATADIR}/applications)
install(FILES org.stunstudio.StunStudio.metainfo.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/metainfo)
install(FILES icons/stun-studio.svg DESTINATION ${CMAKE_INSTALL_DATADIR}/icons/hicolor/scalable/apps)
foreach(size 16 32 48 64 128 256)
  install(FILES icons/stun-studio-${size}.png
          DESTINATION ${CMAKE_INSTALL_DATADIR}/icons/hicolor/${size}x${size}/apps
          RENAME stun-studio.png)
endforeach()
