"""The planner service: the paper's four sub-tasks (propose, ground, verify, check completion) over an
OpenAI-compatible VLM, the embedded offline planner, or the emulator's ground truth."""
