"""Audio-visual emotion perception: face and audio front-ends and the Multi-Channel CNN.

Modules, in the order data flows (clips are read by :mod:`affect.media`):

* :mod:`~affect.perception.face_crops`: dlib/Haar face detection, 64x64 crops, 12-frame means.
* :mod:`~affect.perception.audio`: 16 kHz mono, pre-emphasis, 0.5 s windows, 64x65 log-mels.
* :mod:`~affect.perception.clip`: one clip -> aligned face means and log-mels.
* :mod:`~affect.perception.mccnn`: the MCCNN (shunting inhibition, 300-d features, 5 classes).
* :mod:`~affect.perception.features`, :mod:`~affect.perception.training`,
  :mod:`~affect.perception.plots`, :mod:`~affect.perception.checkpoint`: a data set's inputs
  (cached), channel pre-training then joint training, images, safe checkpoints.
* :mod:`~affect.perception.encoder`: a trained network on clips: ``Perception.encode(clip)``.

Submodules are imported on use (torch, dlib and librosa are heavy to import).
"""
