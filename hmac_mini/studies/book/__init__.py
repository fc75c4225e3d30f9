"""The book's datasets (``datasets``), its trained models (``models``) and their training in
worker processes (``training``): what chapters 2-4 collect and train and chapters 5-7 fly."""
