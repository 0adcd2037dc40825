// Small DOM helpers and the error toasts.
import { ApiError } from './api.js';

export const $ = (id) => document.getElementById(id);

// Creates an element: el('td', {class: 'num', dataset: {state: ''}}, 'text', child, ...).
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'class') node.className = value;
    else if (key === 'dataset') Object.assign(node.dataset, value);
    else if (key === 'text') node.textContent = value;
    else if (key.startsWith('on')) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value === true ? '' : value);
  }
  for (const child of children) {
    if (child === undefined || child === null || child === false) continue;
    node.append(child instanceof Node ? child : String(child));
  }
  return node;
}

export function fmt(value, digits = 3) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return '–';
  return value.toFixed(digits);
}

export function debounce(fn, ms) {
  let timer = null;
  const wrapped = (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => {
      timer = null;
      fn(...args);
    }, ms);
  };
  wrapped.pending = () => timer !== null;
  wrapped.cancel = () => {
    clearTimeout(timer);
    timer = null;
  };
  return wrapped;
}

// Shows an error as the daemon stated it: status, code, message and path when present.
export function showError(err, context) {
  const box = $('toasts');
  let toast;
  if (err instanceof ApiError) {
    toast = el(
      'div',
      { class: 'toast toast-error', role: 'alert', 'data-testid': 'error-toast', dataset: { code: err.code, status: String(err.status) } },
      el('div', { class: 'toast-head' },
        el('span', { class: 'toast-code', 'data-testid': 'error-code' }, err.status ? `${err.status} ${err.code}` : err.code),
        context ? el('span', { class: 'toast-context' }, context) : null),
      el('div', { class: 'toast-message', 'data-testid': 'error-message' }, err.message),
      err.path !== undefined ? el('div', { class: 'toast-path' }, 'path ', el('code', { 'data-testid': 'error-path' }, err.path)) : null,
    );
  } else {
    toast = el('div', { class: 'toast toast-error', role: 'alert', 'data-testid': 'error-toast' },
      el('div', { class: 'toast-head' }, el('span', { class: 'toast-code' }, 'error'), context ? el('span', { class: 'toast-context' }, context) : null),
      el('div', { class: 'toast-message', 'data-testid': 'error-message' }, String(err && err.message ? err.message : err)));
  }
  const close = el('button', { class: 'toast-close', type: 'button', title: 'Dismiss', 'aria-label': 'Dismiss' }, '×');
  close.addEventListener('click', () => toast.remove());
  toast.prepend(close);
  box.prepend(toast);
  while (box.children.length > 4) box.lastElementChild.remove();
  setTimeout(() => toast.remove(), 20000);
}

export function showInfo(text) {
  const box = $('toasts');
  const toast = el('div', { class: 'toast toast-info', 'data-testid': 'info-toast' }, el('div', { class: 'toast-message' }, text));
  box.prepend(toast);
  setTimeout(() => toast.remove(), 3000);
}

// Reads a CSS custom property of the theme (colours shared by canvas, chart and graph).
export function themeColor(name) {
  return getComputedStyle(document.documentElement).getPropertyValue(name).trim();
}

// Calls fn at most once per ms, and once more after the last call of a burst.
export function throttle(fn, ms) {
  let last = 0;
  let timer = null;
  const wrapped = () => {
    const now = Date.now();
    if (timer) return;
    const wait = Math.max(0, last + ms - now);
    timer = setTimeout(() => {
      timer = null;
      last = Date.now();
      fn();
    }, wait);
  };
  wrapped.cancel = () => {
    clearTimeout(timer);
    timer = null;
  };
  return wrapped;
}
