"""The UI side of the add-on's long operators (Set up, Set up from Video, Set Up from Mesh, the imports, Bake):
a timer ticking the operator's modal(), the window's progress bar, the status bar's text and the 3D viewports'
redraw (the panel shows the progress too), all undone by end(). Set up and the imports run their long part in
a worker thread and the ticks only look at it; Bake does one frame per tick on the main thread, because
scene.frame_set and the depsgraph are main-thread only."""


class ModalProgress:
    def __init__(self, operator, context, interval, total=100):
        """Adds `operator`'s modal handler, a timer of `interval` seconds and a progress bar of `total` steps."""
        self._window_manager = context.window_manager
        self._timer = self._window_manager.event_timer_add(interval, window=context.window)
        self._window_manager.progress_begin(0, total)
        self._window_manager.modal_handler_add(operator)

    @staticmethod
    def cancelling(event):
        """Whether `event` asks to cancel (Esc pressed)."""
        return event.type == "ESC" and event.value == "PRESS"

    @staticmethod
    def ticking(event):
        """Whether `event` is the timer's tick (the rest are left to Blender's other handlers)."""
        return event.type == "TIMER"

    def show(self, context, done, text):
        """The progress bar at `done` steps, `text` in the status bar, the viewports' panels redrawn."""
        self._window_manager.progress_update(done)
        context.workspace.status_text_set(text)
        _redraw(context, "VIEW_3D")

    def end(self, context):
        """Removes the timer, the progress bar and the status text."""
        self._window_manager.event_timer_remove(self._timer)
        self._window_manager.progress_end()
        context.workspace.status_text_set(None)
        _redraw(context)


def _redraw(context, area_type=None):
    for area in context.screen.areas:
        if area_type is None or area.type == area_type:
            area.tag_redraw()
