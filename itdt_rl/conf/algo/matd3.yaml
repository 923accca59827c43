# MATD3: twin critics, simultaneous update, teammates from the buffer.
defaults:
  - objective: td3
  - updater: simultaneous
  - exploration: gaussian
  - _self_

name: matd3
