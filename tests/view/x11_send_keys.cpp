// Test helper: presses keys in a window of the X display, found by its title, with
// XSendEvent (so the viewer's keyboard shortcuts can be driven under xvfb-run).
// Usage: x11_send_keys TITLE [KEYSYM...]   (e.g. F5 space n p; none: only look for the window);
// exit 0 sent, 1 window not found,
// 2 usage or no display. Each key is held for 0.7 s: Dear ImGui 1.86 samples key states once a
// frame, so a press released within the same frame would go unseen.
#include <X11/Xlib.h>
#include <X11/Xutil.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

namespace {

Window find_window(Display* display, Window root, const char* title) {
    char* name = nullptr;
    if (XFetchName(display, root, &name) && name) {
        const bool match = std::strcmp(name, title) == 0;
        XFree(name);
        if (match) return root;
    }
    Window parent, *children = nullptr;
    unsigned count = 0;
    Window found = 0;
    if (XQueryTree(display, root, &root, &parent, &children, &count)) {
        for (unsigned i = 0; i < count && !found; ++i) found = find_window(display, children[i], title);
        if (children) XFree(children);
    }
    return found;
}

} // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s TITLE [KEYSYM...]\n", argv[0]);
        return 2;
    }
    Display* display = XOpenDisplay(nullptr);
    if (!display) {
        std::fprintf(stderr, "x11_send_keys: cannot open the display\n");
        return 2;
    }
    const Window window = find_window(display, DefaultRootWindow(display), argv[1]);
    if (!window) {
        std::fprintf(stderr, "x11_send_keys: no window titled '%s'\n", argv[1]);
        XCloseDisplay(display);
        return 1;
    }
    for (int a = 2; a < argc; ++a) {
        const KeySym sym = XStringToKeysym(argv[a]);
        if (sym == NoSymbol) {
            std::fprintf(stderr, "x11_send_keys: unknown key '%s'\n", argv[a]);
            XCloseDisplay(display);
            return 2;
        }
        XKeyEvent key{};
        key.display = display;
        key.window = window;
        key.root = DefaultRootWindow(display);
        key.same_screen = True;
        key.keycode = XKeysymToKeycode(display, sym);
        key.time = CurrentTime;
        const int types[2] = {KeyPress, KeyRelease};
        for (int type : types) {
            key.type = type;
            XSendEvent(display, window, True, type == KeyPress ? KeyPressMask : KeyReleaseMask,
                       reinterpret_cast<XEvent*>(&key));
            XFlush(display);
            std::this_thread::sleep_for(std::chrono::milliseconds(700));
        }
    }
    XCloseDisplay(display);
    return 0;
}
