# Video measurement (`rig measure video`): `make video-set` renders the benchmark's test videos
# into build/video/ (git-ignored), `make bench-video` measures accuracy and speed on them
# (last line: one JSON object).
.PHONY: video-set bench-video

video-set: setup
	@nice $(PY) tests/video/bench_set.py build/video

bench-video: video-set
	@$(PY) tests/video/bench_video.py build/video
