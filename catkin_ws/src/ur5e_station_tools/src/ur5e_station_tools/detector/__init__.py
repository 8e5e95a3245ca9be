"""The lip detector's training side: data set, networks (PyTorch), training, metrics, export."""
