# dexgrasp services, CPU build. One image runs any service:  docker run IMAGE robot
# Build from the repository root:  docker build -f docker/Dockerfile -t dexgrasp .

# --- build stage: a virtual environment with the CPU torch wheel and the project ---------------------
FROM python:3.11-slim AS build
# PyPI's Linux torch wheel is the CUDA build (several GB); the CPU index serves the CPU one. Override for a
# local mirror on an air-gapped network.
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH PIP_NO_CACHE_DIR=1
RUN pip install --index-url "$TORCH_INDEX_URL" torch==2.13.0
WORKDIR /src
COPY pyproject.toml README.md ./
COPY clients clients
COPY services services
COPY sim_robot sim_robot
COPY protos protos
RUN pip install ".[models]" \
 && python -c "import importlib.metadata as m, sys; sys.exit('torchvision' in {d.metadata['Name'] for d in m.distributions()})"

# --- runtime stage: Mesa for offscreen MuJoCo rendering, the venv, nothing else --------------------------
FROM python:3.11-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libegl1 libegl-mesa0 libgl1-mesa-dri \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --create-home --uid 1000 dexgrasp
COPY --from=build /opt/venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH MUJOCO_GL=egl PYTHONUNBUFFERED=1 OMP_WAIT_POLICY=PASSIVE
USER dexgrasp
WORKDIR /home/dexgrasp
ENTRYPOINT ["dexgrasp", "serve"]
CMD ["robot"]
