# lambda-testbed on a full ROS 2 Jazzy base image, with the same pinned Python dependencies as
# scripts/setup.sh (requirements/). Kept consistent with the pip set-up by review (no Docker
# engine runs on the project's development machines).
#   docker build -f docker/Dockerfile -t lambda-testbed .
#   docker compose -f docker/compose.yaml up
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    PYTHONDONTWRITEBYTECODE=1

# Python 3.11 venv as in scripts/setup.sh: the pinned set is built for CPython 3.11.
RUN apt-get update && apt-get install -y --no-install-recommends \
        software-properties-common python3-venv can-utils \
    && add-apt-repository -y ppa:deadsnakes/ppa && apt-get update \
    && apt-get install -y --no-install-recommends python3.11 python3.11-venv \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY requirements/ requirements/
RUN python3.11 -m venv /ws/.venv \
    && /ws/.venv/bin/pip install --no-cache-dir -r requirements/lock.txt -c requirements/constraints.txt

COPY src/ src/
COPY scripts/ scripts/
RUN bash scripts/setup.sh

# Every container shell and command runs with the project environment.
RUN echo ". /ws/env.sh" >> /root/.bashrc
ENTRYPOINT ["/bin/bash", "-c", ". /ws/env.sh && exec \"$@\"", "--"]
CMD ["ros2", "pkg", "executables"]
