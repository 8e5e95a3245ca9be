"""actionlib's SimpleActionClient without its lost-transition race.

``SimpleActionClient.send_goal`` publishes the goal and only then stores the goal handle it tracks
(``self.gh = self.action_client.send_goal(...)``). A server that answers at once (a rejected goal)
can have its status or result processed by a subscriber thread in between: the transition callback
sees a goal handle it does not track, logs "Got a transition callback on a goal handle that we're
not tracking" and drops it, and the client waits for a goal that has ended (the station's fuzz test
saw a refused trajectory goal hang for 60 s this way on a loaded machine). Here the transition and
feedback callbacks wait until ``send_goal`` has stored the handle.
"""
import threading

import actionlib


class SimpleActionClient(actionlib.SimpleActionClient):
    """Drop-in for ``actionlib.SimpleActionClient``."""

    def __init__(self, ns, action_spec):
        self._send_lock = threading.RLock()
        super().__init__(ns, action_spec)

    def send_goal(self, goal, done_cb=None, active_cb=None, feedback_cb=None):
        with self._send_lock:
            super().send_goal(goal, done_cb, active_cb, feedback_cb)

    def _handle_transition(self, gh):
        with self._send_lock:
            super()._handle_transition(gh)

    def _handle_feedback(self, gh, feedback):
        with self._send_lock:
            super()._handle_feedback(gh, feedback)
