// The message box under the sidebar: notes, warnings and errors, newest first, at most six.
// Every message belongs to a scope — what it is about: 'mesh' (uploads, mesh checks), 'net' (picks,
// chain previews), 'decompose' (the decomposition's result and warnings), 'job' (Run, Cancel, the
// job's end) — so that a change drops exactly the messages it makes stale (clearScopes). Errors
// show one short line and what to do; the server's full message and details are one click away
// (a "details" disclosure).

import { ApiError } from '../api/ApiClient.js';

const MAX = 6;
const SHORT = 150; // characters of an error's first line

/** The full text of an error: an API error's message with its code and HTTP status. */
export function errorText( e ) {

	return e instanceof ApiError ? e.message + ( e.code ? '  [' + e.code + ( e.status ? ', HTTP ' + e.status : '' ) + ']' : '' ) : ( e && e.message ) || String( e );

}

/** What to do about an error the server gives for a feature net, or null. */
export function errorHint( e ) {

	const msg = ( e && e.message ) || '';
	if ( /pairs only/i.test( msg ) ) return null; // the page's own refusals say what to do already
	if ( /has no chains/.test( msg ) ) return 'Add a second feature pair and a chain between them, or use "pairs only" with at least 3 features.';
	const min = /needs at least (\d+) features on a genus-(\d+)/.exec( msg );
	if ( min ) return 'Pick at least ' + min[ 1 ] + ' feature pairs' + ( min[ 2 ] === '1' ? ', spread around the hole, the outer rim and both sides.' : ', spread over the surface.' );
	if ( /cannot cut the handle|do not cut the surface into triangular patches/.test( msg ) ) return 'A region has too few features: add features where the ✚ markers show (the area farthest from every feature)' + ( /handle|torus/.test( msg ) ? ', and around the hole and on both sides.' : '.' );
	if ( /around the drawn chain/.test( msg ) ) return 'The chain shown in red crosses the net the features give: remove it, or add features near it.';
	if ( /different genus/.test( msg ) ) return 'Choose two meshes of the same genus.';
	return null;

}

/** The first line of an error: its first clause, at most SHORT characters. */
export function shortText( text ) {

	let s = String( text );
	const cut = s.search( /; |\s\(/ );
	if ( cut > 20 ) s = s.slice( 0, cut );
	if ( s.length > SHORT ) s = s.slice( 0, SHORT - 1 ).replace( /\s+\S*$/, '' ) + '…';
	return s;

}

/** { text, hint, detail } of an error: the short line, what to do, and the full text (null when the short line is all). */
export function errorParts( e ) {

	const full = errorText( e );
	const text = shortText( ( e && e.message ) || full );
	const details = e && e.details && typeof e.details === 'object' && Object.keys( e.details ).length ? '\n' + JSON.stringify( e.details ) : '';
	const detail = text === full && ! details ? null : full + details;
	return { text, hint: errorHint( e ), detail };

}

export class Messages {

	constructor( box ) {

		this.box = box;
		this.items = []; // { el, kind, scope }, newest first

	}

	/**
	 * Shows a message of `kind` (info, warn, error) about `scope`; `detail` (text) goes under a
	 * "details" disclosure. Returns its element (to update or remove it).
	 */
	show( text, kind, { scope = 'general', detail = null, hint = null } = {} ) {

		const el = document.createElement( 'div' );
		el.className = 'msg ' + kind;
		if ( el.dataset ) el.dataset.scope = scope;
		else el.dataset = { scope }; // the tests' fake document
		const line = document.createElement( 'span' );
		line.textContent = text + ( hint ? ' ' + hint : '' );
		el.appendChild( line );
		if ( detail ) {

			const d = document.createElement( 'details' );
			const s = document.createElement( 'summary' );
			s.textContent = 'details';
			const pre = document.createElement( 'pre' );
			pre.textContent = detail;
			d.appendChild( s );
			d.appendChild( pre );
			el.appendChild( d );

		}

		this.box.prepend( el );
		this.items = this.items.filter( ( m ) => m.el.isConnected !== false ); // dropped by hand (note.remove())
		this.items.unshift( { el, kind, scope } );
		while ( this.items.length > MAX ) this.items.pop().el.remove();
		return el;

	}

	/** Shows an error (its short line, hint and details). */
	showError( e, scope = 'general' ) {

		const p = errorParts( e );
		return this.show( p.text, 'error', { scope, detail: p.detail, hint: p.hint } );

	}

	/** Removes the messages of these scopes (kinds: only those kinds, default all). */
	clearScopes( scopes, kinds = null ) {

		this.items = this.items.filter( ( m ) => {

			const drop = scopes.includes( m.scope ) && ( ! kinds || kinds.includes( m.kind ) );
			if ( drop ) m.el.remove();
			return ! drop;

		} );

	}

	/** Texts of the shown messages, newest first (for tests). */
	texts( kind = null ) {

		return this.items.filter( ( m ) => ! kind || m.kind === kind ).map( ( m ) => m.el.textContent === undefined ? '' : m.el.textContent );

	}

	clear() {

		this.box.textContent = '';
		this.items = [];

	}

}
