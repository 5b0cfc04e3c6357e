"""When, within one video frame period, each stateful stage of the perception diagram updates.

Drake performs the updates that fall at one instant simultaneously, each from the state before the
instant; a chain of stages updated together would lag one frame per stage. The stages are staggered
instead: frame k is shown from t_k = k / fps, the hand segmenter takes it at t_k + 0.1 / fps, the
stateless stages after it (flow, neurons) follow at once as functions of its state, the motion history
takes their responses at t_k + 0.2 / fps, the gesture classifier (SNN + running take sums) takes frame
k's perception outputs at t_k + 0.25 / fps, the visuo-motor map's smoothing (which maps frame k with the
GRNN of the gesture recognised so far) takes the map's output at t_k + 0.3 / fps, and the video source
ends the simulation at t_last + 0.9 / fps. So after t_k + 0.5 / fps every output of the diagram reflects
frame k.
"""

LATCH_OFFSET = 0.05    # a live camera source takes its newest frame (before the segmenter reads it)
SEGMENT_OFFSET = 0.1   # fraction of the frame period: hand segmenter (and the frames it keeps)
HISTORY_OFFSET = 0.2   # motion history image
CLASSIFY_OFFSET = 0.25  # SNN and the gesture classifier's take sums
SMOOTH_OFFSET = 0.3     # the visuo-motor map's smoothed joint angles (after the classifier: it reads its verdict)
READ_OFFSET = 0.5      # when a driver or logger reads the outputs of frame k
END_OFFSET = 0.9       # the video source stops the simulation after the last frame


def frame_read_time(frame_index: int, fps: float) -> float:
    """The time at which every output of the perception diagram reflects frame ``frame_index``."""
    return (frame_index + READ_OFFSET) / fps
