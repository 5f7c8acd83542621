"""The PyBullet harness: eye-in-hand camera and Panda client of the service (issue #7).

Layer: reaches the service only through the client library, never by importing :mod:`service`.
"""
