"""What the runs leave behind: reports, files, figures and videos.

report (the run report as dataclasses), files (atomic writes, the trajectory CSV),
figure (the paper-style figure) and video/ (headless MP4 renders). May import the
physics (a video watches the closed loop), `controller` and the shared modules; nothing
of studies, the runner or the command line.
"""
