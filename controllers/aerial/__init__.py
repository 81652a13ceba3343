"""Controllers of the aerial push-and-slide task (papers/001).

Controllers use only the observations and the task's published ``task_info``
(they never import the task package).
"""
